"""The nonlinear plant's right-hand side compiled with numba: the same equations as :mod:`flightsim.plant`.

This is a second formulation of :meth:`flightsim.plant.Plant.derivatives`, for speed only: the
equations (II.1-II.6, Euler kinematics, flat-Earth navigation, the US 1976 atmosphere of
:mod:`flightsim.atmosphere`, thrust lapse) are written out in the same order with the same
operations, reading every constant from a :class:`~flightsim.plant.Plant` through
:func:`plant_parameters`. ``tests/test_jit.py`` checks the two against each other at random states.
The Python plant stays the reference; nothing here is used unless numba is installed
(:data:`AVAILABLE`).

Out-of-model conditions are not raised here (compiled code cannot raise with a message): an altitude
outside the atmosphere model gives NaN derivatives, which the closed-loop runner treats by re-flying
the segment with the Python plant, whose error message names the problem.
"""

from __future__ import annotations

import math

import numpy as np

from . import atmosphere as _atm
from .gravity import EARTH_RADIUS_FT
from .units import FT_PER_M, G0_FT_S2, KG_M3_PER_SLUG_FT3, M_PER_FT

try:  # numba is a dependency, but the package works (slower) where it cannot be installed
    import numba
    AVAILABLE = True
except ImportError:  # pragma: no cover - depends on the environment
    numba = None
    AVAILABLE = False


def njit(fn):
    """numba.njit with the on-disk cache (compiled once per machine), or the plain function without numba."""
    return numba.njit(cache=True, nogil=True)(fn) if AVAILABLE else fn


# ---- atmosphere tables (the constants of flightsim.atmosphere, as arrays)
_H_BASE = np.array(_atm._H_BASE)
_LAPSE = np.array(_atm._LAPSE)
_T_BASE = np.array(_atm._T_BASE)
_P_BASE = np.array(_atm._P_BASE)
_GMR, _R_AIR, _GAMMA, _R0 = _atm._GMR, _atm._R_AIR, _atm._GAMMA, _atm._R0_EARTH
_ALT_MIN, _ALT_MAX = _atm.ALTITUDE_MIN_FT, _atm.ALTITUDE_MAX_FT

# layout of the float parameter vector of plant_parameters()
P_MASS, P_IX, P_IY, P_IZ, P_J, P_DET, P_SPAN, P_CHORD, P_AREA, P_RHO_REF, P_GRAVITY, P_ATM_ALT, P_HAS_AERO = range(13)
N_PLANT_PARAMETERS = 13
_V_MIN = 1e-6  # as flightsim.plant._V_MIN


@njit
def atmosphere_rho_a(altitude_ft):
    """Density [slug/ft^3] and speed of sound [ft/s], as :func:`flightsim.atmosphere.atmosphere_scalar`
    (NaN outside the model)."""
    if not (_ALT_MIN <= altitude_ft <= _ALT_MAX):
        return math.nan, math.nan
    z = altitude_ft * M_PER_FT
    h = _R0 * z / (_R0 + z)
    i = 0
    while i < 6 and h >= _H_BASE[i + 1]:
        i += 1
    tb, pb, lapse = _T_BASE[i], _P_BASE[i], _LAPSE[i]
    dh = h - _H_BASE[i]
    if lapse == 0.0:
        t = tb
        p = pb * math.exp(-_GMR * dh / tb)
    else:
        t = tb + lapse * dh
        p = pb * (tb / t) ** (_GMR / lapse)
    rho = p / (_R_AIR * t)
    a = math.sqrt(_GAMMA * _R_AIR * t)
    return rho / KG_M3_PER_SLUG_FT3, a * FT_PER_M


def plant_parameters(plant):
    """The constants of a :class:`~flightsim.plant.Plant` as arrays for :func:`plant_rhs`.

    Returns ``(pf, aero_const, aero_idx, aero_val, aero_count, aero_ad, engines)``: scalars (layout
    ``P_*``), per coefficient its expansion constant and nonzero (variable index, derivative) terms in
    the plant's order, the alpha-dot derivatives, and per engine (max thrust, density exponent,
    incidence, x, y, z).
    """
    ac = plant.aircraft
    if plant.gravity not in ("constant", "inverse-square"):
        raise ValueError(f"gravity model {plant.gravity!r} has no compiled form")
    pf = np.zeros(N_PLANT_PARAMETERS)
    pf[P_MASS], pf[P_IX], pf[P_IY], pf[P_IZ] = plant._m, plant._Ix, plant._Iy, plant._Iz
    pf[P_J], pf[P_DET] = plant.Ixz_paper, plant._det
    pf[P_GRAVITY] = 0.0 if plant.gravity == "constant" else 1.0
    pf[P_ATM_ALT] = math.nan if plant.atmosphere_altitude_ft is None else float(plant.atmosphere_altitude_ft)
    n_coeff = 6
    aero_const, aero_ad = np.zeros(n_coeff), np.zeros(n_coeff)
    aero_idx, aero_val, aero_count = np.zeros((n_coeff, 11), np.int64), np.zeros((n_coeff, 11)), np.zeros(n_coeff, np.int64)
    if ac.aerodynamics is not None:
        geo = ac.geometry
        pf[P_SPAN], pf[P_CHORD], pf[P_AREA], pf[P_HAS_AERO] = geo.span_ft, geo.chord_ft, geo.wing_area_ft2, 1.0
        for c, (const, pairs) in enumerate(plant._aero_terms):
            aero_const[c] = const
            aero_count[c] = len(pairs)
            for k, (i, d) in enumerate(pairs):
                aero_idx[c, k], aero_val[c, k] = i, d
        aero_ad[:] = plant._aero_ad
    engines = np.zeros((len(ac.engines), 6))
    for k, e in enumerate(ac.engines):
        engines[k] = (e.thrust_max_lbf, e.density_exponent, e.incidence_rad, *e.position_ft)
    if ac.engines:
        pf[P_RHO_REF] = plant._rho_ref
    return pf, aero_const, aero_idx, aero_val, aero_count, aero_ad, engines


@njit
def _loads(c0, c1, c2, c3, c4, c5, qs, sa, ca, span, chord):
    """Body-axis forces and moments from (CL, CD, Cm, CY, Cl, Cn), as flightsim.plant._body_loads."""
    X = qs * (c0 * sa - c1 * ca)
    Z = qs * (-c0 * ca - c1 * sa)
    return X, qs * c3, Z, qs * span * c4, qs * chord * c2, qs * span * c5


@njit
def plant_rhs(x, u, pf, aero_const, aero_idx, aero_val, aero_count, aero_ad, engines, out):
    """Write xdot = f(x, u) of the 12-state plant into ``out`` (order and units of flightsim.state)."""
    ub, v, w, p, q, r, phi, theta, psi, h = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[11]
    de, dtl, dtr, dal, dar, dr = u[0], u[1], u[2], u[3], u[4], u[5]
    m = pf[P_MASS]
    if pf[P_GRAVITY] == 0.0:
        g = G0_FT_S2
    else:
        ratio_g = EARTH_RADIUS_FT / (EARTH_RADIUS_FT + h)
        g = G0_FT_S2 * ratio_g * ratio_g
    rho, a = atmosphere_rho_a(h if math.isnan(pf[P_ATM_ALT]) else pf[P_ATM_ALT])
    vt = math.sqrt(ub * ub + v * v + w * w)
    qbar = 0.5 * rho * vt * vt
    sth, cth = math.sin(theta), math.cos(theta)
    sph, cph = math.sin(phi), math.cos(phi)

    X0 = Y0 = Z0 = L0 = M0 = N0 = 0.0
    Xa = Ya = Za = La = Ma = Na = 0.0
    if pf[P_HAS_AERO] != 0.0:
        span, chord = pf[P_SPAN], pf[P_CHORD]
        alpha = beta = 0.0
        if vt > _V_MIN:
            alpha = math.atan2(w, ub)
            beta = math.asin(max(-1.0, min(1.0, v / vt)))
            hb, hc = span / (2 * vt), chord / (2 * vt)
        else:
            hb = hc = 0.0
        var = (alpha, beta, 0.0, p * hb, q * hc, r * hb, vt / a, de, dal, dar, dr)
        c = np.empty(6)
        for k in range(6):
            const = aero_const[k]
            for j in range(aero_count[k]):
                const += aero_val[k, j] * var[aero_idx[k, j]]
            c[k] = const
        qs = qbar * pf[P_AREA]
        sa, ca = math.sin(alpha), math.cos(alpha)
        X0, Y0, Z0, L0, M0, N0 = _loads(c[0], c[1], c[2], c[3], c[4], c[5], qs, sa, ca, span, chord)
        Xa, Ya, Za, La, Ma, Na = _loads(aero_ad[0] * hc, aero_ad[1] * hc, aero_ad[2] * hc, aero_ad[3] * hc,
                                        aero_ad[4] * hc, aero_ad[5] * hc, qs, sa, ca, span, chord)

    FXt = FZt = Lt = Mt = Nt = 0.0
    if engines.shape[0] > 0:
        ratio = rho / pf[P_RHO_REF]
        for k in range(min(engines.shape[0], 2)):  # engine k is driven by throttle k (dtl, dtr)
            thr = dtl if k == 0 else dtr
            tk = thr * engines[k, 0] * ratio ** engines[k, 1]
            fx, fz = tk * math.cos(engines[k, 2]), -tk * math.sin(engines[k, 2])
            ex, ey, ez = engines[k, 3], engines[k, 4], engines[k, 5]
            FXt += fx
            FZt += fz
            Lt += ey * fz
            Mt += ez * fx - ex * fz
            Nt += -ey * fx

    au = (X0 + FXt) / m - g * sth - q * w + r * v
    aw = (Z0 + FZt) / m + g * cth * cph - p * v + q * ub
    vuw2 = ub * ub + w * w
    denom = vuw2 - (ub * Za - w * Xa) / m
    alpha_dot = (ub * aw - w * au) / denom if vuw2 > _V_MIN ** 2 else 0.0
    out[0] = au + Xa / m * alpha_dot
    out[2] = aw + Za / m * alpha_dot
    out[1] = (Y0 + Ya * alpha_dot) / m + g * cth * sph - r * ub + p * w

    Ix, Iy, Iz, J = pf[P_IX], pf[P_IY], pf[P_IZ], pf[P_J]
    Lm = L0 + La * alpha_dot + Lt
    Mm = M0 + Ma * alpha_dot + Mt
    Nm = N0 + Na * alpha_dot + Nt
    rl = Lm - (Iz - Iy) * q * r - J * q * p
    rn = Nm - (Iy - Ix) * q * p + J * q * r
    out[3] = (Iz * rl - J * rn) / pf[P_DET]
    out[5] = (Ix * rn - J * rl) / pf[P_DET]
    out[4] = (Mm - (Ix - Iz) * p * r - J * (r * r - p * p)) / Iy

    tth = sth / cth
    out[6] = p + tth * (q * sph + r * cph)
    out[7] = q * cph - r * sph
    out[8] = (q * sph + r * cph) / cth
    sps, cps = math.sin(psi), math.cos(psi)
    out[9] = (ub * cth * cps + v * (sph * sth * cps - cph * sps) + w * (cph * sth * cps + sph * sps))
    out[10] = (ub * cth * sps + v * (sph * sth * sps + cph * cps) + w * (cph * sth * sps - sph * cps))
    out[11] = ub * sth - v * sph * cth - w * cph * cth


__all__ = ["AVAILABLE", "plant_parameters", "plant_rhs", "atmosphere_rho_a", "njit"]
