"""Controllers for flightsim: the controller protocol and its implementations.

- :mod:`controllers.base`: the protocol (own states, pure ``derivatives`` and ``output``); how to add one
- :mod:`controllers.lq`: the paper's nominal LQ tracker (III.6-III.8)
- :mod:`controllers.adaptive`: the paper's adaptive failure compensator (III.9-III.12)
- :mod:`controllers.recoverability`: Assumption 3.1 and the matching parameters of III.14/III.16
"""
