"""Compiled closed cycle and gas exchange (numba): one sequential march of both traces.

The physics of :mod:`dualfuel_ros.engine.cycle` (the numpy reference, kept as it is): single-zone
first law with Woschni wall heat, gamma(T), the two-phase Livengood-Wu SOC and the double Wiebe.
The reference solves a whole trace at once and repeats the solution (Picard passes), because the
wall heat and gamma of a step depend on the step's own temperature. This kernel marches the grid
once, step by step, with the reference's integrating-factor step

    T_{i+1} = T_i exp(-dg_i) + exp(-dg_i / 2) (gamma_m - 1) (dQ_comb,i - dQ_wall,i) / (m R),
    dg_i = (gamma_m - 1) d ln V_i,

where gamma_m and dQ_wall,i belong to the step's mid-point state. Two ways to get that state:

- ``corrections`` >= 1: the reference's own mid-point equations (T_m = (T_i + T_{i+1}) / 2,
  p_m = (p_i + p_{i+1}) / 2, Woschni as in :func:`heat_transfer.woschni_coefficient`), solved on
  each step by that many fixed-point evaluations. This converges to the limit of the reference's
  Picard passes (the tests check the two to 1e-6).
- ``corrections`` = 0 (:data:`CORRECTIONS`, the default): one evaluation per step at the mid-point
  temperature extrapolated (quadratically) from the three previous grid points, so that no
  transcendental function sits on the step-to-step dependency chain, and with Woschni's
  p^0.8 T^-0.55 written through the ideal-gas law as (m R / V_m)^0.8 T_m^0.25, whose grid part
  (V_m^-0.8 times the wall area and the step) is computed once per grid. The difference from the
  converged reference is second order in the step: at 0.2 CAD below 1e-3 CAD in SOC and CA50 and
  1e-3 (relative) in pressure over Table 2 (test/test_kernel.py checks 0.02 CAD and 0.2 %).

The Livengood-Wu integral (Eqn 7, both phases) is summed on the motored trace; at SOC the fired
trace branches off the motored one (before SOC they are the same trace), and Woschni's
combustion term needs the motored trace to EVO. With ``corrections`` = 0 (:func:`_march`) this is
evaluated in three passes, each a loop with a short step-to-step dependency chain: the motored
trace to EVO; the Livengood-Wu sum, methane's Arrhenius factors before SOI computed first in a
vectorised loop (:func:`_exp_poly`, within 1 ulp of the library's exp); the double Wiebe from SOC
(vectorised) and the fired trace, Woschni's (1 + x)^0.8 by a division-free series from the last
step's root (:func:`_rise_root`). The same equations as the one-loop :func:`_march_corrected`
(``corrections`` >= 1), which they match to rounding (1e-14 relative).

The compiled functions are cached on disk (numba ``cache=True``; :func:`_cache_dir_fallback`
finds a writable cache directory for an installed package), so only the first run on a machine
pays the compilation. If numba is missing or cannot compile, or ``DUALFUEL_KERNEL=numpy`` is set,
the numpy reference runs and one warning says so; :func:`kernel_name` tells which one runs.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from dualfuel_ros.engine import cycle as ref
from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine import heat_release as hr
from dualfuel_ros.engine import heat_transfer as ht
from dualfuel_ros.engine import ignition as ig
from dualfuel_ros.engine import limits as lim
from dualfuel_ros.engine import thermo as th
from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry

CORRECTIONS = 0
"""Mid-point evaluations per step of the plant's kernel (0: one, extrapolated; see the module
docstring)."""

KERNEL_ENV = "DUALFUEL_KERNEL"
"""Environment variable choosing the implementation: ``numba`` (default) or ``numpy``."""

# constants bound as module globals: numba freezes them into the compiled code
_W_C1, _W_C2 = ht.WOSCHNI_C1, ht.WOSCHNI_C2_COMBUSTION
_WOSCHNI_COEFF = ht.WOSCHNI_COEFF
_WIEBE_A, _M_P, _M_D = hr.WIEBE_A, hr.PREMIXED_SHAPE + 1.0, hr.DIFFUSION_SHAPE + 1.0
_X_O2_AIR = th.X_O2_AIR
_NG_A_MS, _NG_T_ACT = ig.NG_A_MS, ig.NG_T_ACT
_ASSANIS_A_MS, _ASSANIS_PHI_EXP = ig.ASSANIS_A_MS, ig.ASSANIS_PHI_EXP
_ASSANIS_P_EXP, _ASSANIS_T_ACT = ig.ASSANIS_P_EXP, ig.ASSANIS_T_ACT
_IGN_O2_EXP, _NG_INHIBITION = ig.O2_EXPONENT, ig.NG_INHIBITION
_WATSON_A, _WATSON_B, _WATSON_C = hr.WATSON_A, hr.WATSON_B, hr.WATSON_C
_SPEED_EXP, _BURN_O2_EXP = hr.SPEED_EXPONENT, hr.O2_EXPONENT
_PILOT_EXP, _NG_EXP = hr.PILOT_EXPONENT, hr.NG_EXPONENT
_PREMIXED_DURATION, _DIFFUSION_DURATION = hr.PREMIXED_DURATION, hr.DIFFUSION_DURATION
_R_AIR, _R_CH4, _R_BURNED = th.R_AIR, th.R_CH4, th.R_BURNED
_AFR_ST_NG, _AFR_ST_DIESEL = th.AFR_ST_NG, th.AFR_ST_DIESEL
_O2_PER_NG, _O2_PER_DIESEL = th.O2_PER_NG, th.O2_PER_DIESEL
_LHV_NG, _LHV_DIESEL = th.LHV_NG, th.LHV_DIESEL
_DIESEL_EFFICIENCY = gx.DIESEL_EFFICIENCY
_NG_SLIP, _NG_SLIP_DECAY = gx.NG_SLIP_AT_LEAN_LIMIT, gx.NG_SLIP_DECAY
_EXP_UNDERFLOW = 37.5
"""exp(-x) < 2^-54 beyond this: 1 - exp(-x) is exactly 1.0 in double precision."""


def _cache_dir_fallback() -> None:
    """Point numba's cache at a writable directory if the package's own is not.

    Sets NUMBA_CACHE_DIR (unless the user set it) when the package's ``__pycache__`` is not
    writable (an installed, read-only package): ~/.cache or the temporary directory.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    pycache = Path(__file__).resolve().parent / "__pycache__"
    if os.access(pycache if pycache.exists() else pycache.parent, os.W_OK):
        return
    uid = os.getuid() if hasattr(os, "getuid") else 0
    for base in (Path.home() / ".cache", Path(tempfile.gettempdir())):
        target = base / f"dualfuel_ros-numba-{uid}"
        try:
            target.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(target, os.W_OK):
            os.environ["NUMBA_CACHE_DIR"] = str(target)
            return


def _load_numba():
    """Import numba: its ``njit`` and "", or None and the reason the kernel is not used."""
    wanted = os.environ.get(KERNEL_ENV, "numba").strip().lower() or "numba"
    if wanted == "numpy":
        return None, f"{KERNEL_ENV}=numpy"
    if wanted != "numba":
        return None, f"{KERNEL_ENV}={wanted!r} is not one of numba, numpy"
    _cache_dir_fallback()
    try:
        from numba import njit
    except Exception as exc:  # not installed, or a numba/numpy/llvmlite mismatch
        return None, f"numba could not be imported ({type(exc).__name__}: {exc})"
    return njit, ""


_KERNELS = ("_exp_small", "_gamma_m1", "_advance", "_step_exact", "_extrapolate", "_wiebe",
            "_premixed", "_exp_poly", "_exp_small2", "_rise_root", "_wiebe_poly",
            "_march_corrected", "_march", "_march_many", "_trapped_charge_one",
            "_trapped_charge_many", "_ivc_temperature", "_residual_gas_one", "_residual_gas_many")
"""The functions below that numba compiles, on first use (importing numba takes most of a
second, which a program that never runs a cycle should not pay)."""


_EXACT = ("_pcg64_next", "_next_double", "_standard_normal", "_xsl_rr", "_fill_normals",
          "_compose_cycle", "_finish_cycle", "_plant_cycle", "_buffer_views", "_compose_plant",
          "_plant_finish")
_INLINE = ("_pcg64_next", "_next_double", "_standard_normal", "_xsl_rr", "_exp_poly",
           "_exp_small2", "_rise_root", "_wiebe_poly", "_buffer_views")
"""Inlined into their caller by numba (a call per random draw between compiled functions costs
more than the draw)."""
"""Compiled without fastmath (the plant's cycle around the kernel: the numpy functions' bits)."""


def _bind_generator() -> None:
    """Bind numpy's ziggurat tables and the compiled 128-bit LCG step of PCG64.

    The tables are numba's copy of numpy's (``numba.np.random._constants``, the tables of
    numpy's ``ziggurat_constants.h`` that numba's own Generator support uses); the step is one
    128-bit multiply-add in LLVM IR.
    """
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic
    from numba.np.random import _constants as zc

    @intrinsic
    def pcg64_step(typingctx, hi, lo, inc_hi, inc_lo):
        u64 = types.uint64
        sig = types.UniTuple(u64, 2)(u64, u64, u64, u64)

        def codegen(context, builder, signature, args):
            i64, i128 = ir.IntType(64), ir.IntType(128)
            shift = ir.Constant(i128, 64)

            def word(h, low):
                return builder.or_(builder.shl(builder.zext(h, i128), shift),
                                   builder.zext(low, i128))
            s = builder.add(builder.mul(word(args[0], args[1]),
                                        ir.Constant(i128, _PCG64_MULTIPLIER)),
                            word(args[2], args[3]))
            return context.make_tuple(builder, signature.return_type,
                                      [builder.trunc(builder.lshr(s, shift), i64),
                                       builder.trunc(s, i64)])
        return sig, codegen

    @intrinsic
    def pow2i(typingctx, k):  # 2^k: the biased exponent k + 1023 in bits 52-62
        sig = types.float64(types.int64)

        def codegen(context, builder, signature, args):
            i64 = ir.IntType(64)
            bits = builder.shl(builder.add(args[0], ir.Constant(i64, 1023)), ir.Constant(i64, 52))
            return builder.bitcast(bits, ir.DoubleType())
        return sig, codegen

    names = globals()
    names["_pcg64_step"] = pcg64_step
    names["_pow2i"] = pow2i
    names.update(_ZIG_KI=zc.ki_double, _ZIG_WI=zc.wi_double, _ZIG_FI=zc.fi_double,
                 _ZIG_R=float(zc.ziggurat_nor_r), _ZIG_INV_R=float(zc.ziggurat_nor_inv_r))


def _jit_all(njit) -> None:
    """Replace every function of :data:`_KERNELS` by its numba dispatcher (cached on disk).

    fastmath only lets LLVM fuse multiply-adds and use reciprocals: no assumptions about NaN or
    infinity, which the kernel uses to mark "no SOC yet".
    """
    names = globals()
    if names["_ZIG_KI"] is None:
        _bind_generator()
    for name in (*_KERNELS, *_EXACT):
        fn = names[name]
        if not hasattr(fn, "py_func"):
            names[name] = njit(cache=True, nogil=True, error_model="numpy",
                               fastmath={"contract", "arcp"} if name in _KERNELS else False,
                               inline="always" if name in _INLINE else "never")(fn)


# -- compiled building blocks --------------------------------------------------------------------
def _exp_small(x):
    """exp(x) for |x| < 0.01 by its Taylor series to x^5 (relative error < 2e-15)."""
    return 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0)))))


def _gamma_m1(t):
    """gamma(T) - 1 of :func:`thermo.gamma_of_temperature`."""
    return min(max(0.40 - 8.0e-5 * (t - 300.0), 0.24), 0.40)


def _advance(t0, gm1, dlnv, heat, mr):
    """Take the integrating-factor step: T_{i+1} from T_i, gamma - 1 and the step's net heat."""
    e_half = _exp_small(-0.5 * gm1 * dlnv)
    return t0 * e_half * e_half + e_half * heat * gm1 / mr


def _step_exact(tr, pr, i, v1, dlnv, area, dt, mr, dq, w_motion, burning, c2_ref, p_mot_mid, cw,
                t_wall, corrections):
    """Solve step i of the trace (tr, pr) on the reference's mid-point equations.

    ``corrections`` fixed-point evaluations from a linear extrapolation; returns (T_{i+1},
    dQ_wall).
    """
    t0, p0 = tr[i], pr[i]
    t1 = 2.0 * t0 - tr[i - 1] if i > 0 else t0
    q_wall = 0.0
    for _ in range(corrections + (3 if i < 3 else 0)):
        t_mid = 0.5 * (t0 + t1)
        p_mid = 0.5 * (p0 + mr * t1 / v1 * 1e-5)
        w = w_motion
        if burning:
            w += c2_ref * max(100.0 * (p_mid - p_mot_mid), 0.0)
        h = cw * (100.0 * p_mid * w) ** 0.8 * math.exp(-0.55 * math.log(t_mid))
        q_wall = h * area * (t_mid - t_wall) * dt
        t1 = _advance(t0, _gamma_m1(t_mid), dlnv, dq - q_wall, mr)
    return t1, q_wall


def _extrapolate(x, i):
    """Value at i + 1/2 of the quadratic through x[i-3], x[i-2], x[i-1]."""
    return 4.375 * x[i - 1] - 5.25 * x[i - 2] + 1.875 * x[i - 3]


def _wiebe(theta, soc, beta_p, dth_p, dth_d):
    """Double-Wiebe burned fraction at one crank angle (0 before SOC).

    Once a phase's exponential is below half an ulp, 1 - exp is exactly 1, as in the reference.
    """
    z = theta - soc
    if z <= 0.0:
        return 0.0
    u = z / dth_p
    a = _WIEBE_A * (u * u * u if _M_P == 3.0 else u ** _M_P)
    wp = 1.0 if a > _EXP_UNDERFLOW else 1.0 - math.exp(-a)
    u = z / dth_d
    a = _WIEBE_A * (u * u if _M_D == 2.0 else u ** _M_D)
    wd = 1.0 if a > _EXP_UNDERFLOW else 1.0 - math.exp(-a)
    return beta_p * wp + (1.0 - beta_p) * wd


def _premixed(delay_ms, phi_di, diesel_share):
    """:func:`heat_release.premixed_fraction` of one cycle."""
    beta = 1.0 - _WATSON_A * phi_di ** _WATSON_B / max(delay_ms, 1e-3) ** _WATSON_C
    return min(max(min(max(beta, 0.0), 1.0) * diesel_share, 0.02), 0.9)


def _march_corrected(theta, vol, dlnv, dv, mid, area, dtheta, inv_v_mid, wall_grid, bore,
                     displacement, v_ivc, p_ivc, t_ivc, mr, speed, phi_di, phi_ng, x_o2, q_fuel,
                     diesel_share, soi, delay_scale, burn_scale, t_wall, wall_scale, corrections,
                     p_out, t_out, pm_out, xb_out, tm_out):
    """:func:`_march` in one loop over both traces, with the library's exp and log.

    The kernel's ``corrections`` >= 1 (and the reference of its ``corrections`` = 0 passes).
    Run the closed cycle of one charge (wall temperature ``t_wall``, K).

    Woschni's heat-transfer coefficient is multiplied by ``wall_scale``.

    Fills the (K,) traces: fired pressure and temperature, motored pressure, burned fraction,
    motored temperature. Returns (soc, ca50, ignition delay ms, phase-1 Livengood-Wu integral at
    SOI, beta_p, diffusion burn duration CAD, IMEP bar, heat released J, wall heat J).
    """
    n = theta.shape[0]
    cw = _WOSCHNI_COEFF * bore ** -0.2 * wall_scale
    w_motion = _W_C1 * 2.0 * (displacement / (0.25 * math.pi * bore ** 2)) * speed / 60.0
    c2_ref = _W_C2 * displacement * t_ivc / (100.0 * p_ivc * v_ivc)
    dt_per_cad = 1.0 / (6.0 * speed)
    # fast path: dQ_wall = c_wall wall_grid[i] T_m^0.25 (T_m - T_wall) (1 + c2 rise / w)^0.8
    c_wall = cw * (100.0 * w_motion * mr * 1e-5) ** 0.8 * dt_per_cad
    c_rise = c2_ref * 100.0 * mr * 1e-5 / w_motion
    # Livengood-Wu rates: 1/tau_ng = c_ng p exp(-T_ng / T), 1/tau_df = c_df p^1.02 exp(-2100 / T)
    o2_ratio = x_o2 / _X_O2_AIR
    c_ng = o2_ratio / _NG_A_MS
    c_df = 1.0 / (_ASSANIS_A_MS * phi_di ** _ASSANIS_PHI_EXP * o2_ratio ** _IGN_O2_EXP
                  * (1.0 + _NG_INHIBITION * phi_ng) * delay_scale)
    fired = q_fuel > 0.0
    dth_rel = (speed / 1200.0) ** _SPEED_EXP
    dth_p = _PREMIXED_DURATION * dth_rel
    dth_d = (_DIFFUSION_DURATION * dth_rel * o2_ratio ** -_BURN_O2_EXP
             * (phi_di / 0.35) ** _PILOT_EXP * (phi_ng / 0.45) ** _NG_EXP) * burn_scale

    tm_out[0] = t_out[0] = t_ivc
    pm_out[0] = p_out[0] = mr * t_ivc / vol[0] * 1e-5
    xb_out[0] = 0.0
    cum = 0.0
    soc = np.nan
    ng_share = np.nan
    beta_p = 0.0
    q_wall = 0.0
    lw_open = True
    branched = False
    root5 = 1.0
    for i in range(n - 1):
        dt = dtheta[i] * dt_per_cad
        # the motored trace, which is the fired one until SOC
        if corrections == 0 and i >= 3:
            t_mid = _extrapolate(tm_out, i)
            qw = c_wall * wall_grid[i] * math.sqrt(math.sqrt(t_mid)) * (t_mid - t_wall)
            tm1 = _advance(tm_out[i], _gamma_m1(t_mid), dlnv[i], -qw, mr)
        else:
            tm1, qw = _step_exact(tm_out, pm_out, i, vol[i + 1], dlnv[i], area[i], dt, mr, 0.0,
                                  w_motion, False, 0.0, 0.0, cw, t_wall, max(corrections, 1))
        tm_out[i + 1] = tm1
        pm_out[i + 1] = mr * tm1 / vol[i + 1] * 1e-5
        if lw_open:  # Eqn 7: methane alone before SOI, the pilot in the charge after it
            pm = 0.5 * (pm_out[i] + pm_out[i + 1])
            tm = 0.5 * (tm_out[i] + tm1)
            lo, hi = theta[i], theta[i + 1]
            after = min(max((hi - max(lo, soi)) / (hi - lo), 0.0), 1.0)
            rate = 0.0
            if after < 1.0:
                rate += (1.0 - after) * c_ng * pm * math.exp(-min(_NG_T_ACT / tm, 700.0))
            if after > 0.0:
                rate += after * c_df * math.exp(-_ASSANIS_P_EXP * math.log(pm)
                                                - _ASSANIS_T_ACT / tm)
            new = cum + dt * 1e3 * rate
            if lo < soi <= hi:
                w_soi = (soi - lo) / (hi - lo)
                ng_share = cum * (1.0 - w_soi) + new * w_soi
            if np.isnan(soc) and new >= 1.0:
                soc = lo + min(max((1.0 - cum) / max(new - cum, 1e-300), 0.0), 1.0) * (hi - lo)
                if fired:
                    beta_p = _premixed((soc - soi) / (6.0 * speed) * 1e3, phi_di, diesel_share)
                    branched = True
            cum = new
            lw_open = np.isnan(ng_share) or (fired and np.isnan(soc))
        if not branched:
            t_out[i + 1] = tm1
            p_out[i + 1] = pm_out[i + 1]
            xb_out[i + 1] = 0.0
            q_wall += qw
            continue
        # the fired trace, from the grid point before SOC
        xb1 = _wiebe(theta[i + 1], soc, beta_p, dth_p, dth_d)
        dq = q_fuel * (xb1 - xb_out[i])
        burning = mid[i] > soc
        if corrections == 0:
            t_mid = _extrapolate(t_out, i)
            qw = c_wall * wall_grid[i] * math.sqrt(math.sqrt(t_mid)) * (t_mid - t_wall)
            if burning:
                x = c_rise * inv_v_mid[i] * (t_mid - _extrapolate(tm_out, i))
                if x > 0.0:  # (1 + x)^0.8 as y^4, y the fifth root, by Newton from the last one
                    a = 1.0 + x
                    for _ in range(3):
                        y2 = root5 * root5
                        root5 = 0.8 * root5 + 0.2 * a / (y2 * y2)
                    y2 = root5 * root5
                    qw *= y2 * y2
                else:
                    root5 = 1.0
            tf1 = _advance(t_out[i], _gamma_m1(t_mid), dlnv[i], dq - qw, mr)
        else:
            tf1, qw = _step_exact(t_out, p_out, i, vol[i + 1], dlnv[i], area[i], dt, mr, dq,
                                  w_motion, burning, c2_ref, 0.5 * (pm_out[i] + pm_out[i + 1]),
                                  cw, t_wall, corrections)
        t_out[i + 1] = tf1
        p_out[i + 1] = mr * tf1 / vol[i + 1] * 1e-5
        xb_out[i + 1] = xb1
        q_wall += qw
    if not fired:
        soc = np.nan
    work = 0.0
    for i in range(n - 1):
        work += 0.5 * (p_out[i] + p_out[i + 1]) * dv[i]
    x_end = max(xb_out[n - 1], 1e-12)
    ca50 = np.nan
    if fired and xb_out[n - 1] / x_end >= 0.5:
        for j in range(1, n):
            c1 = xb_out[j] / x_end
            if c1 >= 0.5:
                c0 = xb_out[j - 1] / x_end
                frac = min(max((0.5 - c0) / max(c1 - c0, 1e-300), 0.0), 1.0)
                ca50 = theta[j - 1] + frac * (theta[j] - theta[j - 1])
                break
    delay_ms = (soc - soi) / (6.0 * speed) * 1e3
    if np.isnan(soc):  # the reference's premixed share of a cycle without SOC (delay read as 1 ms)
        beta_p = _premixed(1.0, phi_di, diesel_share)
    return (soc, ca50, delay_ms, ng_share, beta_p, dth_d, work / displacement,
            q_fuel * xb_out[n - 1], q_wall)


_LOG2E = 1.4426950408889634
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
"""log2(e), and ln 2 split in two (Cody and Waite 1980, as in fdlibm's exp): k ln 2 is exact
in _LN2_HI's bits."""


def _pow2i(k):
    """2^k for an integer -1022 <= k <= 1023 (:func:`_jit_all` binds it to a bit construction)."""
    return math.ldexp(1.0, int(k))


def _exp_poly(x):
    """exp(x) without a library call, within 1 ulp of the library's over -708 <= x <= 709.

    x = k ln 2 + r with |r| <= ln 2 / 2 (Cody-Waite reduction), exp(r) by its Taylor series to
    r^13 (truncation < 4e-18), times 2^k built from its bits. x is clamped to [-708, 709] (exp
    of less than -708 gives 3.3e-308 instead of a subnormal or 0: the kernel's arguments stay
    above -700). Plain arithmetic, so that LLVM vectorises the loops that call it.
    """
    x = min(max(x, -708.0), 709.0)
    kf = math.floor(x * _LOG2E + 0.5)
    r = (x - kf * _LN2_HI) - kf * _LN2_LO
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    return p * _pow2i(np.int64(kf))


def _exp_small2(x):
    """exp(x) for |x| < 0.01: :func:`_exp_small`'s series, by Estrin's scheme (shorter chain)."""
    x2 = x * x
    return (1.0 + x) + x2 * ((0.5 + x * (1.0 / 6.0)) + x2 * (1.0 / 24.0 + x * (1.0 / 120.0)))


_R1, _R2, _R3, _R4, _R5, _R6 = 0.2, 0.12, 0.088, 0.0704, 0.059136, 0.0512512
"""(1 - e)^(-1/5) = 1 + sum_k R_k e^k, R_k = R_{k-1} (5k - 4) / (5k)."""


def _rise_root(a, z):
    """a^(-1/5) from a guess z (the last step's), without a division.

    e = 1 - a z^5, then z (1 - e)^(-1/5) by its series to e^6 (relative truncation below
    5e-16 for |e| <= 1e-2), repeated while |e| > 1e-2.
    """
    while True:
        z2 = z * z
        e = 1.0 - (a * z) * (z2 * z2)
        e2 = e * e
        p = (1.0 + _R1 * e + e2 * (_R2 + _R3 * e)) + (e2 * e2) * ((_R4 + _R5 * e) + e2 * _R6)
        z = z * p
        if abs(e) <= 1e-2:
            return z


def _wiebe_poly(theta, soc, beta_p, dth_p, dth_d):
    """:func:`_wiebe` with :func:`_exp_poly`, without branches on z (a loop of it vectorises)."""
    z = max(theta - soc, 0.0)
    u = z / dth_p
    a = _WIEBE_A * (u * u * u if _M_P == 3.0 else u ** _M_P)
    wp = 1.0 if a > _EXP_UNDERFLOW else 1.0 - _exp_poly(-a)
    u = z / dth_d
    a = _WIEBE_A * (u * u if _M_D == 2.0 else u ** _M_D)
    wd = 1.0 if a > _EXP_UNDERFLOW else 1.0 - _exp_poly(-a)
    return beta_p * wp + (1.0 - beta_p) * wd


def _march(theta, vol, dlnv, dv, mid, area, dtheta, inv_v_mid, wall_grid, bore, displacement,
           v_ivc, p_ivc, t_ivc, mr, speed, phi_di, phi_ng, x_o2, q_fuel, diesel_share,
           soi, delay_scale, burn_scale, t_wall, wall_scale, corrections, p_out, t_out, pm_out,
           xb_out, tm_out):
    """Run the closed cycle of one charge (wall temperature ``t_wall``, K).

    Woschni's heat-transfer coefficient is multiplied by ``wall_scale``.

    Fills the (K,) traces: fired pressure and temperature, motored pressure, burned fraction,
    motored temperature. Returns (soc, ca50, ignition delay ms, phase-1 Livengood-Wu integral at
    SOI, beta_p, diffusion burn duration CAD, IMEP bar, heat released J, wall heat J).

    ``corrections`` >= 1: :func:`_march_corrected`. ``corrections`` = 0, the plant's: the same
    equations as :func:`_march_corrected`'s extrapolated step, evaluated in three passes, each
    with a short dependency chain per step:

    1. the motored trace to EVO (it does not depend on the SOC), with the integrating-factor
       step written so that T_{i-1} reaches T_{i+1} through as few operations as possible
       (T_{i+1} = (T_i e) e - e (gamma - 1) / (m R) dQ_wall, e = exp(-(gamma - 1) d ln V / 2));
    2. the Livengood-Wu integral on it: methane's Arrhenius factor of every step before the
       SOI first, in a vectorised loop (:func:`_exp_poly`), then the running sum to SOC;
    3. the double Wiebe from SOC (vectorised), then the fired trace from the grid point before
       SOC, with Woschni's combustion term (1 + x)^0.8 = a a^(-1/5) (:func:`_rise_root`), on
       views that start at that point (indices from 0: no negative-index wraparound code); the
       heat release of each step and the motored trace's extrapolated mid-point temperature are
       computed first (vectorised, into slots of the traces the step overwrites), and the fired
       pressure and the work sum after the temperature trace, so that the loop on the
       step-to-step chain reads six arrays instead of ten. The same operations in the same
       order as the one loop they replace: the same bits.

    The results differ from :func:`_march_corrected`'s (``corrections`` = 0) only by rounding
    (1e-14 relative here; test_kernel checks both against the converged reference).
    """
    n = theta.shape[0]
    if corrections != 0 or n < 8:
        return _march_corrected(theta, vol, dlnv, dv, mid, area, dtheta, inv_v_mid, wall_grid,
                                bore, displacement, v_ivc, p_ivc, t_ivc, mr, speed, phi_di,
                                phi_ng, x_o2, q_fuel, diesel_share, soi, delay_scale,
                                burn_scale, t_wall, wall_scale, corrections, p_out, t_out,
                                pm_out, xb_out, tm_out)
    cw = _WOSCHNI_COEFF * bore ** -0.2 * wall_scale
    w_motion = _W_C1 * 2.0 * (displacement / (0.25 * math.pi * bore ** 2)) * speed / 60.0
    c2_ref = _W_C2 * displacement * t_ivc / (100.0 * p_ivc * v_ivc)
    dt_per_cad = 1.0 / (6.0 * speed)
    # dQ_wall = c_wall wall_grid[i] T_m^0.25 (T_m - T_wall) (1 + c2 rise / w)^0.8
    c_wall = cw * (100.0 * w_motion * mr * 1e-5) ** 0.8 * dt_per_cad
    c_rise = c2_ref * 100.0 * mr * 1e-5 / w_motion
    o2_ratio = x_o2 / _X_O2_AIR
    c_ng = o2_ratio / _NG_A_MS
    c_df = 1.0 / (_ASSANIS_A_MS * phi_di ** _ASSANIS_PHI_EXP * o2_ratio ** _IGN_O2_EXP
                  * (1.0 + _NG_INHIBITION * phi_ng) * delay_scale)
    fired = q_fuel > 0.0
    inv_mr = 1.0 / mr
    dth_rel = (speed / 1200.0) ** _SPEED_EXP
    dth_p = _PREMIXED_DURATION * dth_rel
    dth_d = (_DIFFUSION_DURATION * dth_rel * o2_ratio ** -_BURN_O2_EXP
             * (phi_di / 0.35) ** _PILOT_EXP * (phi_ng / 0.45) ** _NG_EXP) * burn_scale

    tm_out[0] = t_out[0] = t_ivc
    pm_out[0] = p_out[0] = mr * t_ivc / vol[0] * 1e-5
    xb_out[0] = 0.0
    # 1. the motored trace to EVO; for now, the running sums of its wall heat and of its work
    # (to step i + 1) into p_out[i + 1] and t_out[i + 1] (the fired trace's sums start from them)
    q_wall = 0.0
    work = 0.0
    pm0 = pm_out[0]
    for i in range(3):
        tm1, qw = _step_exact(tm_out, pm_out, i, vol[i + 1], dlnv[i], area[i],
                              dtheta[i] * dt_per_cad, mr, 0.0, w_motion, False, 0.0, 0.0, cw,
                              t_wall, 1)
        tm_out[i + 1] = tm1
        pm1 = mr * tm1 / vol[i + 1] * 1e-5
        pm_out[i + 1] = pm1
        q_wall += qw
        work += 0.5 * (pm0 + pm1) * dv[i]
        p_out[i + 1] = q_wall
        t_out[i + 1] = work
        pm0 = pm1
    ta, tb, tc, td = tm_out[3], tm_out[2], tm_out[1], tm_out[0]  # T_i, T_{i-1}, T_{i-2}, T_{i-3}
    for i in range(3, n - 1):
        t_mid = 4.375 * tb + (1.875 * td - 5.25 * tc)  # _extrapolate, T_{i-1}'s term last
        u = (c_wall * wall_grid[i]) * (t_mid - t_wall)
        s4 = math.sqrt(math.sqrt(t_mid))
        gm1 = min(max(0.424 - 8.0e-5 * t_mid, 0.24), 0.40)  # _gamma_m1
        e = _exp_small2(gm1 * (-0.5 * dlnv[i]))
        qw = u * s4
        tm1 = (ta * e) * e - (e * (gm1 * inv_mr)) * qw  # _advance
        tm_out[i + 1] = tm1
        pm1 = mr * tm1 / vol[i + 1] * 1e-5
        pm_out[i + 1] = pm1
        q_wall += qw
        work += 0.5 * (pm0 + pm1) * dv[i]
        p_out[i + 1] = q_wall
        t_out[i + 1] = work
        pm0 = pm1
        td, tc, tb, ta = tc, tb, ta, tm1
    # 2. Eqn 7 on the motored trace: methane alone before SOI, the pilot in the charge after it.
    # The steps that end before SOI: their whole increment into xb_out[i + 1] (vectorised)
    n_pre = 0
    while n_pre < n - 1 and theta[n_pre + 1] < soi:
        n_pre += 1
    for i in range(n_pre):
        pm = 0.5 * (pm_out[i] + pm_out[i + 1])
        e_ng = _exp_poly(-min(_NG_T_ACT / (0.5 * (tm_out[i] + tm_out[i + 1])), 700.0))
        xb_out[i + 1] = dtheta[i] * dt_per_cad * 1e3 * (c_ng * pm * e_ng)
    cum = 0.0
    soc = np.nan
    ng_share = np.nan
    beta_p = 0.0
    ib = n - 1  # the fired trace branches off at step ib (none: n - 1)
    for i in range(n - 1):
        lo, hi = theta[i], theta[i + 1]
        if i < n_pre:
            new = cum + xb_out[i + 1]
        else:
            pm = 0.5 * (pm_out[i] + pm_out[i + 1])
            tm = 0.5 * (tm_out[i] + tm_out[i + 1])
            after = min(max((hi - max(lo, soi)) / (hi - lo), 0.0), 1.0)
            rate = 0.0
            if after < 1.0:
                rate += (1.0 - after) * c_ng * pm * _exp_poly(-min(_NG_T_ACT / tm, 700.0))
            if after > 0.0:
                rate += after * c_df * math.exp(-_ASSANIS_P_EXP * math.log(pm)
                                                - _ASSANIS_T_ACT / tm)
            new = cum + dtheta[i] * dt_per_cad * 1e3 * rate
            if lo < soi <= hi:
                w_soi = (soi - lo) / (hi - lo)
                ng_share = cum * (1.0 - w_soi) + new * w_soi
        if np.isnan(soc) and new >= 1.0:
            soc = lo + min(max((1.0 - cum) / max(new - cum, 1e-300), 0.0), 1.0) * (hi - lo)
            if fired:
                beta_p = _premixed((soc - soi) / (6.0 * speed) * 1e3, phi_di, diesel_share)
                ib = i
        cum = new
        if not (np.isnan(ng_share) or (fired and np.isnan(soc))):
            break
    if ib < 3:  # SOC within three steps of IVC: the extrapolation has no history (never here)
        return _march_corrected(theta, vol, dlnv, dv, mid, area, dtheta, inv_v_mid, wall_grid,
                                bore, displacement, v_ivc, p_ivc, t_ivc, mr, speed, phi_di,
                                phi_ng, x_o2, q_fuel, diesel_share, soi, delay_scale,
                                burn_scale, t_wall, wall_scale, corrections, p_out, t_out,
                                pm_out, xb_out, tm_out)
    q_wall = p_out[ib] if ib > 0 else 0.0
    work = t_out[ib] if ib > 0 else 0.0
    for i in range(ib):  # before SOC the fired trace is the motored one
        t_out[i + 1] = tm_out[i + 1]
        p_out[i + 1] = pm_out[i + 1]
        xb_out[i + 1] = 0.0
    # 3. the fired trace from the grid point before SOC, on views that start at step ib (their
    # indices start at 0: no negative-index wraparound in the loops)
    if ib < n - 1:
        m = n - 1 - ib
        xb = xb_out[ib:]
        th = theta[ib:]
        for k in range(m):
            xb[k + 1] = _wiebe_poly(th[k + 1], soc, beta_p, dth_p, dth_d)
        # what does not depend on the fired trace, into the slots the step writes later: the
        # heat release dQ_comb of step k into p_out[ib + k + 1], the motored trace's
        # extrapolated mid-point temperature (T_{i-1..i-3}) into t_out[ib + k + 1]
        pf, tf = p_out[ib:], t_out[ib:]
        tmv = tm_out[ib - 3:]
        for k in range(m):
            pf[k + 1] = q_fuel * (xb[k + 1] - xb[k])
            tf[k + 1] = 4.375 * tmv[k + 2] - 5.25 * tmv[k + 1] + 1.875 * tmv[k]
        wg, dl, iv, md = wall_grid[ib:], dlnv[ib:], inv_v_mid[ib:], mid[ib:]
        z = 1.0  # the last step's a^(-1/5)
        ta, tb, tc, td = t_out[ib], t_out[ib - 1], t_out[ib - 2], t_out[ib - 3]
        for k in range(m):
            dq = pf[k + 1]
            t_mid = 4.375 * tb + (1.875 * td - 5.25 * tc)
            u = (c_wall * wg[k]) * (t_mid - t_wall)
            s4 = math.sqrt(math.sqrt(t_mid))
            gm1 = min(max(0.424 - 8.0e-5 * t_mid, 0.24), 0.40)
            e = _exp_small2(gm1 * (-0.5 * dl[k]))
            b = e * (gm1 * inv_mr)
            if md[k] > soc:  # Woschni's combustion term
                x = (c_rise * iv[k]) * (t_mid - tf[k + 1])
                if x > 0.0:
                    a = 1.0 + x
                    z = _rise_root(a, z)
                    u = u * (a * z)
                else:
                    z = 1.0
            qw = u * s4
            tf1 = ((ta * e) * e + b * dq) - b * qw
            tf[k + 1] = tf1
            q_wall += qw
            td, tc, tb, ta = tc, tb, ta, tf1
        # the fired pressure and the work, off the temperature's dependency chain
        vv, dvv = vol[ib:], dv[ib:]
        for k in range(m):
            pf[k + 1] = mr * tf[k + 1] / vv[k + 1] * 1e-5
        p0 = pf[0]
        for k in range(m):
            p1 = pf[k + 1]
            work += 0.5 * (p0 + p1) * dvv[k]
            p0 = p1
    if not fired:
        soc = np.nan
    x_end = max(xb_out[n - 1], 1e-12)
    ca50 = np.nan
    if fired and xb_out[n - 1] / x_end >= 0.5:
        for j in range(max(ib, 1), n):  # xb_out is 0 up to ib
            c1 = xb_out[j] / x_end
            if c1 >= 0.5:
                c0 = xb_out[j - 1] / x_end
                frac = min(max((0.5 - c0) / max(c1 - c0, 1e-300), 0.0), 1.0)
                ca50 = theta[j - 1] + frac * (theta[j] - theta[j - 1])
                break
    delay_ms = (soc - soi) / (6.0 * speed) * 1e3
    if np.isnan(soc):  # the reference's premixed share of a cycle without SOC (delay read as 1 ms)
        beta_p = _premixed(1.0, phi_di, diesel_share)
    return (soc, ca50, delay_ms, ng_share, beta_p, dth_d, work / displacement,
            q_fuel * xb_out[n - 1], q_wall)


def _march_many(theta, vol, dlnv, dv, mid, area, dtheta, inv_v_mid, wall_grid, bore,
                displacement, v_ivc, p_ivc, t_ivc, mr, speed, phi_di, phi_ng, x_o2, q_fuel,
                diesel_share, soi, delay_scale, burn_scale, t_wall, wall_scale, corrections,
                traces, scalars):
    """:func:`_march` for M charges: ``traces`` (5, M, K), ``scalars`` (M, 9)."""
    for m in range(p_ivc.shape[0]):
        r = _march(theta, vol, dlnv, dv, mid, area, dtheta, inv_v_mid, wall_grid, bore,
                   displacement, v_ivc, p_ivc[m], t_ivc[m], mr[m], speed[m], phi_di[m], phi_ng[m],
                   x_o2[m], q_fuel[m], diesel_share[m], soi[m], delay_scale[m], burn_scale[m],
                   t_wall[m], wall_scale[m], corrections, traces[0, m], traces[1, m],
                   traces[2, m], traces[3, m], traces[4, m])
        for k in range(9):
            scalars[m, k] = r[k]


def _trapped_charge_one(p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual,
                        x_o2_residual, fired, v_ivc, out, k):
    """Compose one trapped charge as :func:`gas_exchange.trapped_charge` does.

    Into column k of ``out`` (20, M): the fields of :data:`_CHARGE_FIELDS`, then those of
    :data:`_COMPOSITION_FIELDS`.
    """
    ng_per_gas = (1.0 - egr) * (phi_ng if fired else 0.0) / _AFR_ST_NG
    r_gas = 290.0
    for _ in range(2):  # as the reference: R from the composition from the mass
        m = p_ivc * 1e5 * v_ivc / (r_gas * t_ivc)
        m_gas = max(m - m_residual, 1e-9) / (1.0 + ng_per_gas)
        y_ng, y_b = ng_per_gas * m_gas / m, (egr * m_gas + m_residual) / m
        r_gas = (1.0 - y_ng - y_b) * _R_AIR + y_ng * _R_CH4 + y_b * _R_BURNED
    m = p_ivc * 1e5 * v_ivc / (r_gas * t_ivc)
    m_gas = max(m - m_residual, 1e-9) / (1.0 + ng_per_gas)
    m_air, m_egr, m_ng = (1.0 - egr) * m_gas, egr * m_gas, ng_per_gas * m_gas
    m_diesel = phi_di * m_air / _AFR_ST_DIESEL if fired else 0.0
    x_o2_intake = (1.0 - egr) * _X_O2_AIR + egr * x_o2_egr
    o2 = x_o2_intake * m_gas + x_o2_residual * m_residual
    eta_ng = 1.0 - _NG_SLIP * math.exp(-(max(phi_ng, 1e-6) - 0.2) / _NG_SLIP_DECAY)
    o2_needed = eta_ng * m_ng * _O2_PER_NG + _DIESEL_EFFICIENCY * m_diesel * _O2_PER_DIESEL
    o2_limit = min(1.0, o2 / max(o2_needed, 1e-30))
    fuel_energy = m_ng * _LHV_NG + m_diesel * _LHV_DIESEL
    q_fuel = o2_limit * (eta_ng * m_ng * _LHV_NG + _DIESEL_EFFICIENCY * m_diesel * _LHV_DIESEL)
    has_fuel = fuel_energy > 0.0
    values = (p_ivc, t_ivc, m, r_gas, speed, phi_di, phi_ng, o2 / m, q_fuel,
              m_diesel * _LHV_DIESEL / max(fuel_energy, 1e-30) if has_fuel else 1.0,
              m_air, m_egr, m_ng, m_diesel, m_residual,
              m_residual / (m_air + m_ng + m_diesel + m_egr),
              q_fuel / max(fuel_energy, 1e-30) if has_fuel else 0.0, x_o2_intake,
              (o2 - o2_limit * o2_needed) / (m + m_diesel), fuel_energy)
    for j in range(20):
        out[j, k] = values[j]


def _trapped_charge_many(p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual,
                         x_o2_residual, fired, v_ivc, out):
    """:func:`_trapped_charge_one` of M charges ((M,) arrays)."""
    for k in range(p_ivc.shape[0]):
        _trapped_charge_one(p_ivc[k], t_ivc[k], speed[k], phi_di[k], phi_ng[k], egr[k],
                            x_o2_egr[k], m_residual[k], x_o2_residual[k], fired[k], v_ivc, out, k)


def _ivc_temperature(t_fresh, t_residual, residual_mass_fraction):
    """:func:`gas_exchange.ivc_temperature` (scalars or arrays)."""
    return (1.0 - residual_mass_fraction) * t_fresh + residual_mass_fraction * t_residual


def _residual_gas_one(p_evo, t_evo, p_exhaust, clearance_volume):
    """:func:`gas_exchange.residual_gas` of one cycle: (m_r kg, T_r K)."""
    gamma = 1.0 + _gamma_m1(t_evo)
    t_r = t_evo * (p_exhaust / p_evo) ** ((gamma - 1.0) / gamma)
    return p_exhaust * 1e5 * clearance_volume / (_R_BURNED * t_r), t_r


def _residual_gas_many(p_evo, t_evo, p_exhaust, clearance_volume, m_out, t_out):
    """:func:`gas_exchange.residual_gas` of M cycles."""
    for k in range(p_evo.shape[0]):
        m_out[k], t_out[k] = _residual_gas_one(p_evo[k], t_evo[k], p_exhaust[k], clearance_volume)


# -- the plant's cycle around the closed cycle, compiled (one call at IVC, one at the SOI) --------
# Compiled without fastmath (:data:`_EXACT`): the same operations in the same order as the numpy
# functions they replace (gas_exchange.fresh_charge_temperature, ivc_temperature,
# overlap_backflow, limits.trace_quantities, pressure_sensor.PressureSensor.measure), so that they
# give the same bits; the kernels they call (_trapped_charge_one, _ivc_temperature,
# _residual_gas_one) keep their own flags, as when the plant called them one by one, and the
# plant calls _march itself from Python, as closed_cycle does.
_COOLANT, _CP_EGR = gx.COOLANT_TEMPERATURE, gx.CP_RATIO_EGR
_WALL_LOAD_SLOPE, _FUELLING_REF = gx.INDUCTION_WALL_LOAD_SLOPE, gx.FUELLING_REFERENCE
_BACKPRESSURE = gx.BACKPRESSURE_RATIO
_RING_BETA, _RING_GAMMA, _RING_R = lim.RINGING_BETA, lim.RINGING_GAMMA, lim.RINGING_R

PLANT_PAR = ("bore", "displacement", "v_ivc", "t_wall", "wall_scale", "clearance_volume",
             "overlap_area", "overlap_cad", "gain", "noise", "thermal_shock", "full_scale",
             "offset_drift", "offset_max")
"""Rows of the per-cylinder constants array of :func:`_finish_cycle` (overlap_area 0: none)."""

PLANT_RESULTS = (*("soc", "ca50", "ignition_delay_ms", "ng_integral_at_soi", "premixed_fraction",
                   "burn_duration_diffusion", "imep", "q_released", "q_wall"),
                 "p_max", "dp_max", "ringing_intensity", "t_max", "residual_mass", "residual_t",
                 "offset")
"""What :func:`_finish_cycle` writes into its ``res`` array, in this order."""


_PCG64_MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341
"""PCG64's 128-bit LCG multiplier (O'Neill 2014; numpy's PCG_DEFAULT_MULTIPLIER_128)."""
_U1, _U8, _U11, _U58, _U63, _U64 = (np.uint64(v) for v in (1, 8, 11, 58, 63, 64))
_UFF, _M52 = np.uint64(0xFF), np.uint64(0x000FFFFFFFFFFFFF)
_ZIG_KI = _ZIG_WI = _ZIG_FI = None  # numpy's ziggurat tables, bound by _jit_all
_ZIG_R = _ZIG_INV_R = 0.0


def _pcg64_step(hi, lo, inc_hi, inc_lo):
    """Advance PCG64's 128-bit state (hi, lo) by one LCG step: s * multiplier + inc (mod 2^128).

    The reference in Python integers; :func:`_jit_all` replaces it by one 128-bit multiply-add
    in LLVM (a numba intrinsic).
    """
    s = ((int(hi) << 64) | int(lo)) * _PCG64_MULTIPLIER + ((int(inc_hi) << 64) | int(inc_lo))
    s &= (1 << 128) - 1
    return np.uint64(s >> 64), np.uint64(s & ((1 << 64) - 1))


def _pcg64_next(st):
    """Return numpy's PCG64 next_uint64 (step, then the XSL-RR output) of state ``st``.

    ``st`` (4,) uint64: state high and low words, increment high and low words; advanced.
    """
    hi, lo = _pcg64_step(st[0], st[1], st[2], st[3])
    st[0] = hi
    st[1] = lo
    return _xsl_rr(hi, lo)


def _next_double(st):
    """Return numpy's PCG64 next_double: the top 53 bits of next_uint64 over 2^53."""
    return np.float64(_pcg64_next(st) >> _U11) * (1.0 / 9007199254740992.0)


def _standard_normal(st):
    """Return one ``Generator.standard_normal()`` draw from the PCG64 state ``st`` (advanced).

    numpy's random_standard_normal: the 256-layer ziggurat of Marsaglia and Tsang (2000) with
    numpy's tables, and its tail and wedge tests; the same draws as numpy's generator, for the
    plant's pressure-sensor noise without numpy's per-call overhead.
    """
    while True:
        r = _pcg64_next(st)
        idx = r & _UFF
        r >>= _U8
        rabs = (r >> _U1) & _M52
        x = np.float64(rabs) * _ZIG_WI[idx]
        if r & _U1:
            x = -x
        if rabs < _ZIG_KI[idx]:
            return x
        if idx == 0:
            while True:
                xx = -_ZIG_INV_R * np.log1p(-_next_double(st))
                yy = -np.log1p(-_next_double(st))
                if yy + yy > xx * xx:
                    return -(_ZIG_R + xx) if (rabs >> _U8) & _U1 else _ZIG_R + xx
        if (_ZIG_FI[idx - 1] - _ZIG_FI[idx]) * _next_double(st) + _ZIG_FI[idx] < np.exp(
                -0.5 * x * x):
            return x


def _compose_cycle(p_im, t_im, speed, phi_di, phi_ng, egr, x_o2_egr, residual_mass, residual_t,
                   residual_o2, r_gas, fired, v_ivc, t_wall, eps_cooler, eps_induction, out):
    """Compose one cylinder's trapped charge at IVC (plant.compose_charge), into ``out`` (20, 1).

    T_fresh of :func:`gas_exchange.fresh_charge_temperature` from the EGR cooler's and the
    induction's effectiveness (their exp and power evaluated by numpy, passed in), T_IVC by
    four passes of the mixing fixed point, then :func:`_trapped_charge_one`. Returns T_IVC, K.
    """
    t_egr = residual_t - eps_cooler * (residual_t - _COOLANT)
    w_air, w_egr = 1.0 - egr, egr * _CP_EGR
    t_mix = (w_air * t_im + w_egr * t_egr) / (w_air + w_egr)
    fuelling = (phi_di + phi_ng) * (1.0 - egr) * p_im / t_mix
    t_w = t_wall + _WALL_LOAD_SLOPE * (fuelling / _FUELLING_REF - 1.0)
    t_fresh = t_mix + eps_induction * (t_w - t_mix)
    pv = p_im * 1e5 * v_ivc
    t_ivc = t_fresh
    for _ in range(4):
        y_r = residual_mass * r_gas * t_ivc / pv
        t_ivc = _ivc_temperature(t_fresh, residual_t, y_r)
    _trapped_charge_one(p_im, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, residual_mass,
                        residual_o2, fired, v_ivc, out, 0)
    return t_ivc


def _xsl_rr(hi, lo):
    """PCG64's output function (XSL-RR) of the 128-bit state (hi, lo): next_uint64's value."""
    x = hi ^ lo
    rot = hi >> _U58
    return (x >> rot) | (x << ((_U64 - rot) & _U63))


def _fill_normals(st, out):
    """Fill ``out`` with ``Generator.standard_normal`` draws from the PCG64 state ``st``.

    The draws of :func:`_standard_normal`, one after the other (the same ziggurat, tail and
    wedge tests, the same order of the generator's steps), with the state in local variables
    for the whole buffer and written back to ``st`` (4,) uint64 at the end.
    """
    hi, lo, inc_hi, inc_lo = st[0], st[1], st[2], st[3]
    for k in range(out.shape[0]):
        while True:
            hi, lo = _pcg64_step(hi, lo, inc_hi, inc_lo)
            r = _xsl_rr(hi, lo)
            idx = r & _UFF
            r >>= _U8
            rabs = (r >> _U1) & _M52
            x = np.float64(rabs) * _ZIG_WI[idx]
            if r & _U1:
                x = -x
            if rabs < _ZIG_KI[idx]:
                break
            if idx == 0:
                while True:
                    hi, lo = _pcg64_step(hi, lo, inc_hi, inc_lo)
                    u = np.float64(_xsl_rr(hi, lo) >> _U11) * (1.0 / 9007199254740992.0)
                    xx = -_ZIG_INV_R * np.log1p(-u)
                    hi, lo = _pcg64_step(hi, lo, inc_hi, inc_lo)
                    u = np.float64(_xsl_rr(hi, lo) >> _U11) * (1.0 / 9007199254740992.0)
                    yy = -np.log1p(-u)
                    if yy + yy > xx * xx:
                        x = -(_ZIG_R + xx) if (rabs >> _U8) & _U1 else _ZIG_R + xx
                        break
                break
            hi, lo = _pcg64_step(hi, lo, inc_hi, inc_lo)
            u = np.float64(_xsl_rr(hi, lo) >> _U11) * (1.0 / 9007199254740992.0)
            if (_ZIG_FI[idx - 1] - _ZIG_FI[idx]) * u + _ZIG_FI[idx] < np.exp(-0.5 * x * x):
                break
        out[k] = x
    st[0] = hi
    st[1] = lo


def _finish_cycle(grid, par, plan, angles, z, st, scratch, p, p_meas, res, offset, speed, p_im,
                  t_ivc):
    """One cylinder's cycle after its closed cycle, compiled in one call.

    The plant calls :func:`_march` first, exactly as :func:`closed_cycle` does (from Python,
    so that it is the same compiled code: inlined into a caller, LLVM may contract its
    multiply-adds differently), into ``p`` (K,) and ``scratch`` (5, K: temperature, motored
    pressure, burned fraction, motored temperature, and a row for the grid's pressure slopes).
    ``grid`` (10, K): :func:`plant_grid`;
    ``par``: :data:`PLANT_PAR`; ``plan`` (2, J) int and ``angles`` (J,): the pressure sensor's
    samples (bracket, case, true angle). The sensor's random steps, in :meth:`PressureSensor.
    measure`'s order (the offset's drift step, then one standard normal per sample): from its
    PCG64 state ``st`` (4,) uint64 (advanced here; the samples' normals go to ``z`` first,
    :func:`_fill_normals`), or, if ``st`` is empty, from ``z`` (J,) (the offset step then taken
    by the caller). Fills
    ``p_meas`` (J,): the sensor's reading (gain p + offset + noise + thermal shock, clipped at
    full scale), and ``res[9:]`` of :data:`PLANT_RESULTS`: limits.trace_quantities of the true
    trace and residual_state (blow-down residual plus the overlap backflow).
    """
    theta = grid[0]
    n = theta.shape[0]
    # limits.trace_quantities: p_max, dp_max, T_max = T_IVC p V / (p_0 V_0), ringing intensity
    # T_max = max(T_IVC p_i V_i) / (p_0 V_0): rounding is monotonic, so max(a_i) / d is
    # max(a_i / d) bit for bit, with one division instead of K
    vol = grid[9]
    slope_p = scratch[4]  # (p[i+1] - p[i]) / (theta[i+1] - theta[i]): numpy.interp's slope too
    for i in range(n - 1):
        slope_p[i] = (p[i + 1] - p[i]) / (theta[i + 1] - theta[i])
    # the maxima by selects (no branch per point), four partial maxima of each (interleaved
    # points: four short select chains instead of one long one), then combined: the maximum of
    # a NaN-free set does not depend on the order it is taken in (ties are equal values); a
    # NaN anywhere: the loop below, which gives the reference's NaN (np.max propagates it)
    pa = pb = pc = pd = p[0]
    wa = wb = wc = wd = t_ivc * p[0] * vol[0]
    nan = (pa != pa) | (wa != wa)
    for q in range((n - 1) // 4):
        i = 4 * q + 1
        v0, v1, v2, v3 = p[i], p[i + 1], p[i + 2], p[i + 3]
        w0, w1 = t_ivc * v0 * vol[i], t_ivc * v1 * vol[i + 1]
        w2, w3 = t_ivc * v2 * vol[i + 2], t_ivc * v3 * vol[i + 3]
        pa = v0 if v0 > pa else pa
        pb = v1 if v1 > pb else pb
        pc = v2 if v2 > pc else pc
        pd = v3 if v3 > pd else pd
        wa = w0 if w0 > wa else wa
        wb = w1 if w1 > wb else wb
        wc = w2 if w2 > wc else wc
        wd = w3 if w3 > wd else wd
        nan |= ((v0 != v0) | (v1 != v1) | (v2 != v2) | (v3 != v3)
                | (w0 != w0) | (w1 != w1) | (w2 != w2) | (w3 != w3))
    for i in range(4 * ((n - 1) // 4) + 1, n):
        v = p[i]
        w = t_ivc * v * vol[i]
        pa = v if v > pa else pa
        wa = w if w > wa else wa
        nan |= (v != v) | (w != w)
    da = db = dc = dd = slope_p[0]
    nan |= da != da
    for q in range((n - 2) // 4):
        i = 4 * q + 1
        d0, d1, d2, d3 = slope_p[i], slope_p[i + 1], slope_p[i + 2], slope_p[i + 3]
        da = d0 if d0 > da else da
        db = d1 if d1 > db else db
        dc = d2 if d2 > dc else dc
        dd = d3 if d3 > dd else dd
        nan |= (d0 != d0) | (d1 != d1) | (d2 != d2) | (d3 != d3)
    for i in range(4 * ((n - 2) // 4) + 1, n - 1):
        d = slope_p[i]
        da = d if d > da else da
        nan |= d != d
    p_max = max(max(pa, pb), max(pc, pd))
    pv_max = max(max(wa, wb), max(wc, wd))
    dp_max = max(max(da, db), max(dc, dd))
    if nan:
        p_max, pv_max, dp_max = p[0], t_ivc * p[0] * vol[0], slope_p[0]
        for i in range(1, n):
            v = p[i]
            if v > p_max or v != v:
                p_max = v
            v = t_ivc * p[i] * vol[i]
            if v > pv_max or v != v:
                pv_max = v
            if i < n - 1:
                v = slope_p[i]
                if v > dp_max or v != v:
                    dp_max = v
    t_max = pv_max / (p[0] * vol[0])
    dm = dp_max if (dp_max > 0.0 or dp_max != dp_max) else 0.0
    b = _RING_BETA * (dm * 1e5 * 6.0 * speed)
    res[9], res[10], res[12] = p_max, dp_max, t_max
    res[11] = b * b / (2.0 * _RING_GAMMA * (p_max * 1e5)) * math.sqrt(
        _RING_GAMMA * _RING_R * t_max) * 1e-6
    # the pressure sensor's reading of the true trace
    gain, noise, shock, full_scale = par[8], par[9], par[10], par[11]
    if st.shape[0] == 4:  # the random steps: the offset's, then the samples' normals into z
        if par[12] > 0.0:
            step = 0.0 + par[12] * _standard_normal(st)
            offset = min(max(offset + step, -par[13]), par[13])
        if noise > 0.0:
            _fill_normals(st, z)
    res[15] = offset
    xb = scratch[2]
    xb_end = max(xb[n - 1], 1e-12)
    for k in range(p_meas.shape[0]):
        # numpy.interp's value at the sample's true angle x (the same operations as its
        # arr_interp); kind 0: x inside [theta[j], theta[j+1]), 1: on theta[j], 2/3: left/right
        j, kind, x = plan[0, k], plan[1, k], angles[k]
        if kind == 0:
            slope = slope_p[j]
            y = slope * (x - theta[j]) + p[j]
            if np.isnan(y):
                y = slope * (x - theta[j + 1]) + p[j + 1]
                if np.isnan(y) and p[j] == p[j + 1]:
                    y = p[j]
        else:
            y = p[j] if kind == 1 else p[0] if kind == 2 else p[n - 1]
        v = gain * y + offset
        if noise > 0.0:
            v = v + (0.0 + noise * z[k])
        if shock > 0.0:  # the same interpolation of the burned fraction
            if kind == 0:
                slope = (xb[j + 1] - xb[j]) / (theta[j + 1] - theta[j])
                y = slope * (x - theta[j]) + xb[j]
                if np.isnan(y):
                    y = slope * (x - theta[j + 1]) + xb[j + 1]
                    if np.isnan(y) and xb[j] == xb[j + 1]:
                        y = xb[j]
            else:
                y = xb[j] if kind == 1 else xb[0] if kind == 2 else xb[n - 1]
            v = v + -shock * y / xb_end
        p_meas[k] = full_scale if v > full_scale else v
    # residual_state: blow-down to the exhaust back-pressure, plus the overlap backflow
    p_exh = _BACKPRESSURE * p_im
    m_r, t_r = _residual_gas_one(p[n - 1], scratch[0][n - 1], p_exh, par[5])
    m_bf = 0.0
    if par[6] > 0.0:
        dp = max(p_exh - p_im, 0.0) * 1e5
        rho = p_exh * 1e5 / (_R_BURNED * t_r)
        m_bf = par[6] * math.sqrt(2.0 * rho * dp) * par[7] / (6.0 * speed)
    res[13], res[14] = m_r + m_bf, t_r


def _plant_cycle(grid, par, plan, angles, z, st, scratch, p, p_meas, res, comp, soi, delay_scale,
                 burn_scale, corrections, offset, speed, p_im, t_ivc):
    """Run one cylinder's closed cycle and the rest: :func:`_march`, :func:`_finish_cycle`.

    One call from the plant instead of two (each call from Python unpacks every argument).
    :func:`_march` gets the arguments :func:`closed_cycle` gives it, in the same types: the
    charge of :func:`_compose_cycle`'s ``comp`` (20, 1) (its ``mass * r_gas`` the same one
    product), the grid rows 0-8 of ``grid``, bore, displacement and V_IVC from ``par``
    (:data:`PLANT_PAR`), ``corrections`` as a run-time argument (not a constant compiled in, so
    that the compiled march is the one closed_cycle calls: test_plant_compiled checks the plant
    against closed_cycle bit for bit). Its results go to ``res[:9]`` (:data:`PLANT_RESULTS`),
    the traces to ``p`` and ``scratch[:4]``; the rest as :func:`_finish_cycle`.
    """
    r = _march(grid[0], grid[1], grid[2], grid[3], grid[4], grid[5], grid[6], grid[7], grid[8],
               par[0], par[1], par[2], comp[0, 0], comp[1, 0], comp[2, 0] * comp[3, 0],
               comp[4, 0], comp[5, 0], comp[6, 0], comp[7, 0], comp[8, 0], comp[9, 0], soi,
               delay_scale, burn_scale, par[3], par[4], corrections, p, scratch[0], scratch[1],
               scratch[2], scratch[3])
    for k in range(9):
        res[k] = r[k]
    _finish_cycle(grid, par, plan, angles, z, st, scratch, p, p_meas, res, offset, speed, p_im,
                  t_ivc)


def _buffer_views(buf, k, j):
    """Return the views of a cylinder's buffer (:func:`plant_buffer`) as the plant's arrays.

    ``buf`` (15 K + 50 + 2 J,): grid (10, K) and scratch (5, K) rows, then ``par`` (14),
    ``comp`` (20, 1), ``res`` (16), the sensor's normals ``z`` (J) and true angles (J).
    """
    rows = buf[:15 * k].reshape((15, k))
    o = 15 * k
    return (rows[:10], rows[10:], buf[o:o + 14], buf[o + 14:o + 34].reshape((20, 1)),
            buf[o + 34:o + 50], buf[o + 50:o + 50 + j], buf[o + 50 + j:o + 50 + 2 * j])


def _compose_plant(buf, k, j, p_im, t_im, speed, phi_di, phi_ng, egr, x_o2_egr, residual_mass,
                   residual_t, residual_o2, r_gas, fired, eps_cooler, eps_induction):
    """:func:`_compose_cycle` into the buffer's ``comp`` (V_IVC and T_wall from its ``par``).

    One array to pass from Python instead of one per row. Returns (T_IVC K, the charge's gas
    constant J/(kg K), its residual mass fraction x_r).
    """
    _, _, par, comp, _, _, _ = _buffer_views(buf, k, j)
    t_ivc = _compose_cycle(p_im, t_im, speed, phi_di, phi_ng, egr, x_o2_egr, residual_mass,
                           residual_t, residual_o2, r_gas, fired, par[2], par[3], eps_cooler,
                           eps_induction, comp)
    return t_ivc, comp[3, 0], comp[15, 0]


def _plant_finish(buf, plan, st, p, p_meas, soi, delay_scale, burn_scale, corrections, offset,
                  speed, p_im, t_ivc):
    """:func:`_plant_cycle` on the views of a cylinder's buffer (:func:`_buffer_views`).

    Five arrays to pass from Python instead of eleven (each costs about 0.2 us to unbox). The
    same compiled :func:`_march` and :func:`_finish_cycle`, on arrays of the same types. Returns
    what the plant keeps: (soc, ca50, imep, p_max, dp_max, ringing_intensity, residual mass,
    residual temperature, the sensor's offset, the exhaust's O2 mass fraction).
    """
    grid, scratch, par, comp, res, z, angles = _buffer_views(buf, p.shape[0], p_meas.shape[0])
    _plant_cycle(grid, par, plan, angles, z, st, scratch, p, p_meas, res, comp, soi,
                 delay_scale, burn_scale, corrections, offset, speed, p_im, t_ivc)
    return (res[0], res[1], res[6], res[9], res[10], res[11], res[13], res[14], res[15],
            comp[18, 0])


# -- the Python interface ------------------------------------------------------------------------
_SCALAR_FIELDS = ("soc", "ca50", "ignition_delay_ms", "ng_integral_at_soi", "premixed_fraction",
                  "burn_duration_diffusion", "imep", "q_released", "q_wall")
_CHARGE_FIELDS = ("p_ivc", "t_ivc", "mass", "r_gas", "speed", "phi_di", "phi_ng", "x_o2",
                  "q_fuel", "diesel_share")
_COMPOSITION_FIELDS = ("m_air", "m_egr", "m_ng", "m_diesel", "m_residual", "x_r",
                       "combustion_efficiency", "x_o2_intake", "x_o2_exhaust", "fuel_energy")


def _grid_arrays(grid: ref.GridGeometry) -> tuple:
    """Return the grid's arrays as the kernel takes them (contiguous 1-D).

    With the grid-only part of the wall heat; computed once per grid and kept on it.
    """
    arrays = getattr(grid, "_kernel_arrays", None)
    if arrays is None:
        theta, vol, dlnv, dv, mid, area, dtheta = (
            np.ascontiguousarray(np.ravel(a), dtype=float) for a in
            (grid.theta, grid.volume, grid.dlnv, grid.dv, grid.mid, grid.area, grid.dtheta))
        inv_v_mid = 0.5 * (1.0 / vol[1:] + 1.0 / vol[:-1])
        wall_grid = inv_v_mid ** 0.8 * area * dtheta
        g = grid.geometry
        arrays = grid._kernel_arrays = (theta, vol, dlnv, dv, mid, area, dtheta, inv_v_mid,
                                        wall_grid, float(g.bore), float(g.displacement),
                                        float(grid.v_ivc))
    return arrays


def _column(x, m: int) -> np.ndarray:
    """Return ``x`` as a contiguous float (m,) array.

    Without numpy's broadcasting machinery in the plant's cases (a Python float, or already
    such an array).
    """
    if type(x) is np.ndarray and x.shape == (m,) and x.dtype == np.float64 \
            and x.flags.c_contiguous:
        return x
    if isinstance(x, (float, int)):
        return np.array((float(x),)) if m == 1 else np.full(m, float(x))
    return np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (m,)))


def _scalar(x) -> float:
    """Return a float from a Python number or a one-element array."""
    return float(x) if isinstance(x, (float, int)) else float(np.asarray(x, dtype=float).item())


_LAST_GRID: list = [None, None, None]


def _grid(theta, geometry: EngineGeometry) -> ref.GridGeometry:
    """Return :func:`cycle.grid_geometry`, remembering the last grid and geometry objects.

    The plant passes the same ones every cycle: then no element-by-element comparison.
    """
    last = _LAST_GRID
    if theta is not None and theta is last[0] and geometry is last[1]:
        return last[2]
    grid = ref.grid_geometry(theta, geometry)
    if theta is not None:
        last[:] = [theta, geometry, grid]
    return grid


@functools.lru_cache(maxsize=16)
def ivc_volume(geometry: EngineGeometry = TABLE1) -> float:
    """Return the cylinder volume at IVC, m^3 (computed once per geometry)."""
    return float(geometry.volume(geometry.theta_ivc))


def _compiled_closed_cycle(charge: ref.Charge, soi, geometry: EngineGeometry = TABLE1,
                           theta=None, delay_scale=1.0, burn_scale=1.0, t_wall=ht.T_WALL,
                           wall_scale=1.0, corrections: int = CORRECTIONS) -> ref.CycleResult:
    grid = _grid(theta, geometry)
    m = charge.mass.shape[0]
    traces = np.empty((5, m, grid.theta.shape[0]))
    if m == 1:  # one cycle (the plant): scalars in, no per-field array conversions
        c = charge
        r = _march(*_grid_arrays(grid), float(c.p_ivc[0]), float(c.t_ivc[0]),
                   float(c.mass[0] * c.r_gas[0]), float(c.speed[0]), float(c.phi_di[0]),
                   float(c.phi_ng[0]), float(c.x_o2[0]), float(c.q_fuel[0]),
                   float(c.diesel_share[0]),
                   *(_scalar(x) for x in (soi, delay_scale, burn_scale, t_wall, wall_scale)),
                   int(corrections), *traces[:, 0])
        scalars = np.array(r)[None, :]
        return ref.CycleResult(theta=grid.theta, pressure=traces[0], temperature=traces[1],
                               p_motored=traces[2], burned_fraction=traces[3],
                               p_evo=traces[0][:, -1], t_evo=traces[1][:, -1],
                               **dict(zip(_SCALAR_FIELDS, scalars.T)))
    scalars = np.empty((m, len(_SCALAR_FIELDS)))
    _march_many(*_grid_arrays(grid), *(_column(x, m) for x in (
        charge.p_ivc, charge.t_ivc, charge.mass * charge.r_gas, charge.speed, charge.phi_di,
        charge.phi_ng, charge.x_o2, charge.q_fuel, charge.diesel_share, soi, delay_scale,
        burn_scale, t_wall, wall_scale)), int(corrections), traces, scalars)
    return ref.CycleResult(theta=grid.theta, pressure=traces[0], temperature=traces[1],
                           p_motored=traces[2], burned_fraction=traces[3],
                           p_evo=traces[0][:, -1], t_evo=traces[1][:, -1],
                           **dict(zip(_SCALAR_FIELDS, scalars.T)))


def _compiled_trapped_charge(p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual,
                             x_o2_residual, fired, geometry: EngineGeometry = TABLE1):
    args = (p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual, x_o2_residual, fired)
    if all(type(a) is float or type(a) is int or type(a) is bool for a in args):
        out = np.empty((20, 1))  # one cycle (the plant): no numpy broadcasting
        _trapped_charge_one(*(float(a) for a in args[:9]), bool(fired), ivc_volume(geometry),
                            out, 0)
    else:
        cols = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in args))
        cols = [np.ascontiguousarray(c) for c in cols]
        out = np.empty((20, cols[0].shape[0]))
        _trapped_charge_many(*cols[:9], cols[9] != 0.0, ivc_volume(geometry), out)
    charge = ref.Charge(**dict(zip(_CHARGE_FIELDS, out[:10])))
    return gx.Composition(charge=charge, **dict(zip(_COMPOSITION_FIELDS, out[10:])))


def _compiled_residual_gas(p_evo, t_evo, p_exhaust, geometry: EngineGeometry = TABLE1):
    p_evo = np.atleast_1d(np.asarray(p_evo, dtype=float))
    m = p_evo.shape[0]
    m_r, t_r = np.empty(m), np.empty(m)
    _residual_gas_many(np.ascontiguousarray(p_evo), _column(t_evo, m), _column(p_exhaust, m),
                       float(geometry.clearance_volume), m_r, t_r)
    return m_r, t_r


def plant_grid(theta, geometry: EngineGeometry) -> np.ndarray:
    """Return the (10, K) grid array :func:`_finish_cycle` takes for one cylinder's geometry.

    Rows 0-8: :func:`_grid_arrays` (the per-step rows padded with 0 to K), row 9: V(theta) as
    :func:`limits.trace_quantities` computes it (``geometry.volume(theta)``).
    """
    arrays = _grid_arrays(ref.grid_geometry(theta, geometry))
    k = arrays[0].shape[0]
    grid = np.zeros((10, k))
    for row, a in enumerate(arrays[:9]):
        grid[row, :a.shape[0]] = a
    grid[9] = geometry.volume(np.asarray(theta, dtype=float))
    return grid


def plant_constants(theta, geometry: EngineGeometry, t_wall: float, wall_scale: float,
                    sensor) -> np.ndarray:
    """Return the :data:`PLANT_PAR` array of one cylinder (``sensor``: its PressureSensor)."""
    g = _grid_arrays(ref.grid_geometry(theta, geometry))
    orifice = gx.overlap_orifice(geometry)
    area, cad = orifice if orifice is not None else (0.0, 0.0)
    s = sensor.spec
    return np.array([g[9], g[10], g[11], t_wall, wall_scale, float(geometry.clearance_volume),
                     area, cad, sensor.gain, s.noise,
                     s.thermal_shock if s.thermal_shock > 0 else 0.0, s.full_scale,
                     s.offset_drift, s.offset_max], dtype=float)


def plant_buffer(theta, geometry: EngineGeometry, t_wall: float, wall_scale: float,
                 sensor) -> np.ndarray:
    """Return one cylinder's buffer of :func:`_plant_finish` (layout: :func:`_buffer_views`).

    :func:`plant_grid`, :func:`plant_constants` and the sensor's true angles filled in; the
    scratch rows, ``comp``, ``res`` and ``z`` are written by the compiled calls.
    """
    k, j = theta.shape[0], sensor.true_angles.shape[0]
    buf = np.zeros(15 * k + 50 + 2 * j)
    buf[:10 * k] = plant_grid(theta, geometry).ravel()
    o = 15 * k
    buf[o:o + 14] = plant_constants(theta, geometry, t_wall, wall_scale, sensor)
    buf[o + 50 + j:] = sensor.true_angles
    return buf


def buffer_views(buf: np.ndarray, k: int, j: int) -> tuple:
    """Return the numpy views of :func:`plant_buffer` ``buf`` (:func:`_buffer_views`)."""
    fn = _buffer_views
    return getattr(fn, "py_func", fn)(buf, k, j)


def composition_from(out: np.ndarray) -> gx.Composition:
    """Return the :class:`gas_exchange.Composition` of :func:`_compose_cycle`'s (20, 1) array."""
    out = np.array(out, dtype=float)
    return gx.Composition(charge=ref.Charge(**dict(zip(_CHARGE_FIELDS, out[:10]))),
                          **dict(zip(_COMPOSITION_FIELDS, out[10:])))


_state = {"name": None, "compile_s": None, "reason": "", "fused": True}


def _compile() -> None:
    """Compile (or load from the cache) every kernel on a small sample.

    On any failure fall back to the reference with one warning.
    """
    if _state["name"] is not None:
        return
    t0 = time.perf_counter()
    njit, reason = _load_numba()
    if njit is None:
        _fallback(reason)
        return
    try:
        _jit_all(njit)
        # both paths of each function: one cycle (the plant) and M cycles (steady_state)
        for p_ivc in (3.0, np.array([3.0, 3.5])):
            comp = _compiled_trapped_charge(p_ivc, 380.0, 1200.0, 0.4, 0.4, 0.2, 0.1, 2e-4,
                                            0.1, True)
            res = _compiled_closed_cycle(comp.charge, -10.0)
            _compiled_residual_gas(res.p_evo, res.t_evo, 3.3)
        _ivc_temperature(300.0, 800.0, 0.03)
        _compile_plant_cycle()
    except Exception as exc:  # numba typing/lowering errors, a broken LLVM, an unwritable cache
        _fallback(f"the numba kernel did not compile ({type(exc).__name__}: {exc})")
        return
    _state.update(name="numba", compile_s=time.perf_counter() - t0)


def _compile_plant_cycle() -> None:
    """Compile (or load) :func:`_compose_cycle` and :func:`_finish_cycle` on the plant's types."""
    theta = ref.crank_grid(TABLE1)
    grid = plant_grid(theta, TABLE1)
    k = theta.shape[0]
    comp = np.empty((20, 1))
    t_ivc = _compose_cycle(3.0, 300.0, 1200.0, 0.4, 0.4, 0.25, 0.1, 2e-4, 800.0, 0.1, 290.0, True,
                           ivc_volume(TABLE1), 450.0, 0.9, 0.3, comp)
    scratch, p = np.empty((5, k)), np.empty(k)
    _march(*grid[:9], TABLE1.bore, TABLE1.displacement, ivc_volume(TABLE1),
           *comp[:2, 0].tolist(), comp[2, 0] * comp[3, 0], *comp[4:10, 0].tolist(), -5.0, 1.0,
           1.0, 450.0, 1.0, CORRECTIONS, p, *scratch[:4])
    par = np.array([TABLE1.bore, TABLE1.displacement, ivc_volume(TABLE1), 450.0,
                    1.0, TABLE1.clearance_volume, 1e-4, 20.0, 1.0, 0.05, 0.5, 600.0, 0.05, 0.3])
    angles = np.ascontiguousarray(theta[1:-1])
    plan = np.zeros((2, angles.shape[0]), dtype=np.int64)
    plan[0] = np.arange(1, k - 1)
    plan[1] = 1
    for st in (np.array([1, 2, 3, 5], dtype=np.uint64), np.zeros(0, dtype=np.uint64)):
        _finish_cycle(grid, par, plan, angles, np.zeros(angles.shape[0]), st, scratch, p,
                      np.empty(angles.shape[0]), np.empty(len(PLANT_RESULTS)), 0.0, 1200.0, 3.0,
                      t_ivc)
        _plant_cycle(grid, par, plan, angles, np.zeros(angles.shape[0]), st, scratch, p,
                     np.empty(angles.shape[0]), np.empty(len(PLANT_RESULTS)), comp, -5.0, 1.0, 1.0,
                     CORRECTIONS, 0.0, 1200.0, 3.0, t_ivc)
    j = angles.shape[0]
    buf = np.zeros(15 * k + 50 + 2 * j)
    buf[:10 * k] = grid.ravel()
    buf[15 * k:15 * k + 14] = par
    buf[15 * k + 50 + j:] = angles
    t_ivc = _compose_plant(buf, k, j, 3.0, 300.0, 1200.0, 0.4, 0.4, 0.25, 0.1, 2e-4, 800.0, 0.1,
                           290.0, True, 0.9, 0.3)[0]
    for st in (np.array([1, 2, 3, 5], dtype=np.uint64), np.zeros(0, dtype=np.uint64)):
        _plant_finish(buf, plan, st, p, np.empty(j), -5.0, 1.0, 1.0, CORRECTIONS, 0.0, 1200.0,
                      3.0, t_ivc)


def compiled_entry(fn, args: tuple):
    """Return the compiled ``fn`` for the types of ``args``, called without its dispatcher.

    numba's entry point of that overload (:meth:`numba.core.dispatcher.Dispatcher.compile`,
    compiled or loaded from the cache): the same machine code as a call through the
    dispatcher, without the dispatcher's type resolution of every argument on every call
    (about 0.2 us per array argument). The caller must pass arguments of exactly these types on
    every call (the plant's per-cylinder arrays and Python floats). ``fn`` itself if it is not
    compiled.
    """
    if not hasattr(fn, "compile"):
        return fn
    from numba import typeof
    return fn.compile(tuple(typeof(a) for a in args))


def fused() -> bool:
    """Tell whether the plant runs its cycle compiled.

    Through :func:`_compose_cycle`, :func:`_march` and :func:`_finish_cycle`: numba runs and
    :func:`unfused` is not in effect.
    """
    if _state["name"] is None:
        _compile()
    return _state["name"] == "numba" and _state["fused"]


@contextlib.contextmanager
def unfused():
    """Run the block with the plant's numpy helpers around the compiled kernel, one by one.

    The path before the plant's cycle was compiled (trapped charge, residual gas, limits and
    the pressure sensor in numpy): the reference the tests compare the fused path with.
    """
    saved = _state["fused"]
    _state["fused"] = False
    try:
        yield
    finally:
        _state["fused"] = saved


def _fallback(reason: str) -> None:
    _state.update(name="numpy", compile_s=0.0, reason=reason)
    warnings.warn(f"dualfuel_ros: the compiled closed-cycle kernel is not used ({reason}); "
                  f"running the numpy reference implementation (slower: see dualfuel bench)",
                  RuntimeWarning, stacklevel=3)


@contextlib.contextmanager
def implementation(name: str):
    """Run the block with ``"numpy"`` (the reference) or ``"numba"`` (if it loaded).

    Without a warning: for A/B measurements and tests.
    """
    _compile()
    if name not in ("numpy", "numba"):
        raise ValueError(f"implementation {name!r} must be numba or numpy")
    if name == "numba" and _state["name"] != "numba":
        raise RuntimeError(f"the numba kernel is not available ({_state['reason']})")
    saved = _state["name"]
    _state["name"] = name
    try:
        yield
    finally:
        _state["name"] = saved


def kernel_name() -> str:
    """``"numba"`` when the compiled kernel runs, ``"numpy"`` when the reference does."""
    _compile()
    return _state["name"]


def kernel_info() -> dict:
    """Describe the implementation that runs.

    Its name, the seconds its compilation (or cache load) took in this process, how many
    functions came from numba's cache, and why the reference runs if it does.
    """
    _compile()
    info = {"kernel": _state["name"], "compile_s": _state["compile_s"],
            "reason": _state["reason"] if _state["name"] == "numpy" else ""}
    if _state["name"] == "numba":
        info["cache_hits"] = int(sum(sum(f.stats.cache_hits.values()) for f in
                                     (_march, _march_many, _trapped_charge_one)))
        info["cache_dir"] = os.environ.get("NUMBA_CACHE_DIR", "") or str(
            Path(__file__).resolve().parent / "__pycache__")
    return info


def closed_cycle(charge: ref.Charge, soi, geometry: EngineGeometry = TABLE1, theta=None,
                 delay_scale=1.0, burn_scale=1.0, t_wall=ht.T_WALL,
                 wall_scale=1.0) -> ref.CycleResult:
    """:func:`cycle.closed_cycle`, compiled: same arguments, same :class:`cycle.CycleResult`.

    Parameters
    ----------
    charge : cycle.Charge
        The trapped charge of M cycles at IVC.
    soi : float or (M,) array
        Start of injection, CAD aTDC.
    geometry : EngineGeometry
        The engine (default Table 1).
    theta : (K,) array, optional
        The crank grid (default :func:`cycle.crank_grid`).
    delay_scale, burn_scale : float or (M,) array
        Multipliers on the pilot ignition delay and the diffusion burn duration (1 = none).
    t_wall : float or (M,) array
        Wall temperature, K (default :data:`heat_transfer.T_WALL`).
    wall_scale : float or (M,) array
        Multiplier on the wall heat transfer (case key ``plant.wall_heat_scale``; 1 = Woschni).

    Returns
    -------
    cycle.CycleResult
        Traces (M, K) and per-cycle results, from the compiled march (see the module docstring)
        or, when it is not available, from the numpy reference.
    """
    if _state["name"] is None:
        _compile()
    if _state["name"] == "numba":
        return _compiled_closed_cycle(charge, soi, geometry, theta, delay_scale, burn_scale,
                                      t_wall, wall_scale)
    return ref.closed_cycle(charge, np.asarray(soi, dtype=float), geometry, theta, delay_scale,
                            burn_scale, t_wall, wall_scale)


def trapped_charge(p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual, x_o2_residual,
                   fired, geometry: EngineGeometry = TABLE1) -> gx.Composition:
    """:func:`gas_exchange.trapped_charge`, compiled (same arguments and result)."""
    if _state["name"] is None:
        _compile()
    fn = _compiled_trapped_charge if _state["name"] == "numba" else gx.trapped_charge
    return fn(p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual, x_o2_residual,
              fired, geometry)


def residual_gas(p_evo, t_evo, p_exhaust, geometry: EngineGeometry = TABLE1):
    """:func:`gas_exchange.residual_gas`, compiled (same arguments and result)."""
    if _state["name"] is None:
        _compile()
    fn = _compiled_residual_gas if _state["name"] == "numba" else gx.residual_gas
    return fn(p_evo, t_evo, p_exhaust, geometry)


def ivc_temperature(t_fresh, t_residual, residual_mass_fraction):
    """:func:`gas_exchange.ivc_temperature`, compiled for Python floats (same result)."""
    if _state["name"] is None:
        _compile()
    if _state["name"] == "numba" and isinstance(residual_mass_fraction, float) \
            and isinstance(t_fresh, float) and isinstance(t_residual, float):
        return _ivc_temperature(t_fresh, t_residual, residual_mass_fraction)
    return gx.ivc_temperature(t_fresh, t_residual, residual_mass_fraction)
