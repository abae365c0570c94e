"""Controllers for flightsim: the controller protocol and its implementations."""
