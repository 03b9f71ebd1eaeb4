"""The closed-form model against direct evaluation of its definitions and the paper's claims."""

from __future__ import annotations

import itertools
import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from acqsim import theory
from acqsim.scenario.model import link_budget, load_scenario
from paths import MEDIUM, WEAK

# ---------------------------------------------------------------- helpers ---


def stare_survival(x: float, eta: float, p_r: float, c: float, e_a: float) -> float:
    """P(E_1 > x) for scan-stare, from the definitions of eqs. (13), (15)-(17).

    Field n+1 costs n (E_U + E_a) before it starts; within the field the receiver
    is found at energy e_S ~ Exp(mean C) (eq. 13) with probability P_R if e_S <= E_U.
    """
    e_u = c * eta  # pi U^2 P_t/(v d) = C eta
    p_s = -math.expm1(-eta) * p_r
    period = e_u + e_a
    n = math.floor(x / period) if period > 0 else 0
    y = x - n * period
    if y <= e_u:
        return (1 - p_s) ** n * (1 - p_r * (-math.expm1(-y / c)))
    return (1 - p_s) ** (n + 1)


def integrate_survival(fn, period: float, e_u: float, q: float, fields: int = 3) -> float:
    """Integral of a survival function over [0, inf), field by field.

    The survival is renewal-periodic, S(x + period) = q S(x) (a failed field
    starts afresh), so the integral over [0, inf) is the integral over the
    first ``fields`` fields divided by 1 - q**fields; integrating three fields
    numerically checks that property too.
    """
    total = 0.0
    for n in range(fields):
        a = n * period
        total += integrate.quad(fn, a, a + e_u, epsabs=0, epsrel=1e-13, limit=200)[0]
        if period > e_u:
            total += integrate.quad(fn, a + e_u, a + period, epsabs=0, epsrel=1e-13)[0]
    return total / (1 - q**fields)


params = st.fixed_dictionaries(
    {
        "eta": st.floats(0.05, 6.0),
        "p_r": st.floats(0.1, 0.999),
        "c": st.floats(1.0, 500.0),
        "e_a": st.floats(0.0, 50.0),
    }
)


# -------------------------------------------------- closed form vs sums ---


@settings(max_examples=40, deadline=None)
@given(params)
def test_stare_closed_form_equals_series(p: dict[str, float]) -> None:
    """Eq. (19) closed form = the series of eq. (16)/(19) integrated numerically, 1e-9 rel."""
    eta, p_r, c, e_a = p["eta"], p["p_r"], p["c"], p["e_a"]
    e_u = c * eta
    p_s = -math.expm1(-eta) * p_r
    # first line of eq. (19): sum_n (1-P_S)^n P_R int_0^{E_U} [n(E_U+E_a) + e] f(e) de
    f = lambda e: math.exp(-e / c) / c  # noqa: E731  (eq. 13)
    m0 = integrate.quad(f, 0, e_u, epsrel=1e-13, epsabs=0)[0]
    m1 = integrate.quad(lambda e: e * f(e), 0, e_u, epsrel=1e-13, epsabs=0)[0]
    series = 0.0
    n = 0
    while (1 - p_s) ** n > 1e-17:
        series += (1 - p_s) ** n * p_r * (n * (e_u + e_a) * m0 + m1)
        n += 1
    closed = theory.stare_energy(eta, p_r, c, e_a)
    assert closed == pytest.approx(series, rel=1e-9)
    # and the mean of the survival function of eq. (17)
    surv = integrate_survival(
        lambda x: stare_survival(x, eta, p_r, c, e_a), e_u + e_a, e_u, 1 - p_s
    )
    assert closed == pytest.approx(surv, rel=1e-9)


@settings(max_examples=30, deadline=None)
@given(params)
def test_dual_closed_form_equals_min_of_two(p: dict[str, float]) -> None:
    """Eq. (34) = E[2 min(E_1, E_2)] integrated from eqs. (28)-(29), 1e-9 rel.

    E[2 min] = 2 int_0^inf P(E_1 > x)^2 dx with E_1, E_2 independent scan-stare
    energies (the definition of eq. 28); eqs. (30)-(35) are not used here.
    """
    eta, p_r, c, e_a = p["eta"], p["p_r"], p["c"], p["e_a"]
    e_u = c * eta
    p_s = -math.expm1(-eta) * p_r
    expect = 2 * integrate_survival(
        lambda x: stare_survival(x, eta, p_r, c, e_a) ** 2, e_u + e_a, e_u, (1 - p_s) ** 2
    )
    closed = theory.dual_energy(eta, p_r, c, e_a)
    assert closed == pytest.approx(expect, rel=1e-9)
    # eqs. (32)-(34): E~_S / P~_U + (1/P~_S - 1)(E~_U + E~_a) is the same number
    ps2 = theory.dual_p_success(p_s)
    via_parts = theory.dual_energy_single(eta, p_r, c) / theory.dual_p_fou(eta, p_r) + (
        1 / ps2 - 1
    ) * (2 * e_u + 2 * e_a)
    assert closed == pytest.approx(via_parts, rel=1e-9)


def test_single_field_energy_eq14() -> None:
    """E_S of eq. (14) is the integral of e f(e) over [0, E_U]."""
    c, eta = 37.0, 0.845
    e_u = c * eta
    direct = integrate.quad(lambda e: e * math.exp(-e / c) / c, 0, e_u, epsrel=1e-13)[0]
    assert theory.energy_single(eta, c) == pytest.approx(direct, rel=1e-12)


# ------------------------------------------------------ numerical edges ---


def _stare_mp(eta: float, p_r: float, c: float, e_a: float) -> mpmath.mpf:
    """Eq. (19) in the paper's own form, in 50-digit arithmetic."""
    with mpmath.workdps(50):
        e = mpmath.e ** mpmath.mpf(eta)
        pr = mpmath.mpf(p_r)
        return c * (e * eta * (1 - pr) / ((e - 1) * pr) + 1) + e_a * (e * (1 - pr) + pr) / (
            (e - 1) * pr
        )


def _dual_mp(eta: float, p_r: float, c: float, e_a: float) -> mpmath.mpf:
    """Eqs. (34)-(35) in the paper's own form, in 50-digit arithmetic (vd = 1, pi k^2 P~_t = C)."""
    with mpmath.workdps(50):
        e = mpmath.e ** mpmath.mpf(eta)
        pr = mpmath.mpf(p_r)
        h = e**2 * (pr * (4 - 3 * pr) + 2 * eta * (1 - pr) ** 2) - 4 * e * pr * (1 - pr) - pr**2
        num = 2 * e_a * (e * (1 - pr) + pr) ** 2 + c * h
        return num / ((e - 1) * pr * (e * (2 - pr) + pr))


@pytest.mark.parametrize("eta", [1e-8, 1e-5, 1e-3, 0.1, 1.0, 5.0, 20.0, 50.0])
@pytest.mark.parametrize("p_r", [1e-6, 0.3, 0.95, 1 - 1e-9, 1.0])
def test_closed_forms_at_the_edges(eta: float, p_r: float) -> None:
    """Finite and within 1e-10 of 50-digit evaluation for eta in [1e-8, 50], P_R -> 0, 1."""
    c, e_a = 80.0, 1.0
    for ours, ref in (
        (theory.stare_energy(eta, p_r, c, e_a), _stare_mp(eta, p_r, c, e_a)),
        (theory.dual_energy(eta, p_r, c, e_a), _dual_mp(eta, p_r, c, e_a)),
    ):
        assert math.isfinite(ours)
        assert ours == pytest.approx(float(ref), rel=1e-10)


def test_tau_to_zero_is_finite() -> None:
    scen = load_scenario(MEDIUM)
    pt = theory.model_point(scen, coverage=1e-9)
    assert math.isfinite(pt.stare_energy_J) and pt.stare_energy_J > 1e6


# ------------------------------------------------- the paper's claims ---


def _energy(scen, mode: str, **kw: float) -> float:
    pt = theory.model_point(scen, **kw)
    return pt.stare_energy_J if mode == "scan-stare" else pt.dual_energy_J


@pytest.mark.parametrize("mode", ["scan-stare", "dual-scan"])
@pytest.mark.parametrize("tau", [0.2, 0.35, 0.5])
@pytest.mark.parametrize("sigma_urad", [0.0, 10.0, 20.0])
def test_sign_claims_at_d_opt(mode: str, tau: float, sigma_urad: float) -> None:
    """At d = d_opt: dE/domega > 0 (eqs. 23, 40), dE/dtau < 0 (eqs. 24, 41), dE/dd = 0 (20, 36).

    Central differences of the closed form; d follows d_opt(omega, tau) in the
    omega and tau derivatives, as in the paper's eqs. (22) and (39).
    """
    scen = load_scenario(MEDIUM, {"vibration.std_urad": sigma_urad})
    sigma = scen.vibration_std
    omega = scen.divergence

    def e(om: float, t: float, d: float | None = None) -> float:
        d = theory.pitch_opt(om, sigma, t) if d is None else d
        return _energy(scen, mode, omega=om, coverage=t, pitch=d)

    h = 1e-4
    d_e_d_om = (e(omega * (1 + h), tau) - e(omega * (1 - h), tau)) / (2 * omega * h)
    # tau = 1/2 is a kink since P_SNR = min(2 tau, 1): the claim is for tau <= 1/2,
    # so take the backward difference there
    if tau + h * tau > 0.5:
        d_e_d_tau = (e(omega, tau) - e(omega, tau - h * tau)) / (tau * h)
    else:
        d_e_d_tau = (e(omega, tau + h * tau) - e(omega, tau - h * tau)) / (2 * tau * h)
    assert d_e_d_om > 0
    assert d_e_d_tau < 0
    d0 = theory.pitch_opt(omega, sigma, tau)
    base = e(omega, tau, d0)
    assert e(omega, tau, d0 * 1.01) > base and e(omega, tau, d0 * 0.99) > base


@pytest.mark.parametrize("eta", np.linspace(0.01, 8, 40).tolist())
def test_h_bound_and_j_negative(eta: float) -> None:
    """Eq. (38): H(eta, P_R) >= e^{2 eta} - 1; eq. (42): J(eta, P_R) < 0 for P_R in (0, 1]."""
    for p_r in np.linspace(0.01, 1.0, 25):
        h = theory.h_dual(eta, p_r) * math.exp(2 * eta)
        assert h >= (math.expm1(2 * eta)) * (1 - 1e-12)
        e = math.exp(eta)
        j = (
            e**3 * ((3 - 2 * eta) * (2 - p_r) ** 2 + 2 * eta - 4)
            + e * (5 * p_r - 4) * p_r
            + e**2 * (p_r**2 * (2 * eta - 7) + 16 * p_r - 2 * eta - 8)
            - p_r**2
        )
        assert j < 0


@pytest.mark.parametrize("p_v", [0.1, 0.5, 0.95, 0.999])
@pytest.mark.parametrize("ea_h", [0.01, 0.2, 1.0, 10.0])
def test_g_has_one_root(p_v: float, ea_h: float) -> None:
    """G of eq. (45) changes sign exactly once on (0, 3(E^_a + 1)], at eta_opt_dual."""
    grid = np.linspace(1e-9, 3 * (ea_h + 1), 20001)
    g = np.array([theory.g_dual(x, p_v, ea_h) for x in grid])
    assert np.count_nonzero(np.diff(np.sign(g)) != 0) == 1
    root = theory.eta_opt_dual(ea_h, p_v)
    assert abs(theory.g_dual(root, p_v, ea_h)) < 1e-9 * math.exp(2 * root)


def test_eta_opt_minimises_the_closed_form() -> None:
    """eta_opt (eqs. 26, 45) is where E_M, E~_M at d_opt, tau = 1/2 are smallest over U."""
    scen = load_scenario(MEDIUM)
    opt = theory.optimum(scen)
    d = opt["spiral_pitch_rad"]
    for mode, key in (("scan-stare", "scan_stare"), ("dual-scan", "dual_scan")):
        u_opt = scen.kappa * math.sqrt(2 * opt[key]["eta"])
        e0 = _energy(scen, mode, pitch=d, coverage=0.5, fou=u_opt)
        for f in (0.98, 1.02):
            assert _energy(scen, mode, pitch=d, coverage=0.5, fou=u_opt * f) > e0


def test_fits_against_exact_roots(capsys: pytest.CaptureFixture[str]) -> None:
    """Eqs. (27), (47) vs exact roots over E^_a in [0.01, 10], P_V in [0.1, 1).

    The paper claims the fitted U_opt is within 1 % of the exact one, and the
    energy at it within 1e-3 % (scan-stare) and 1e-2 % (dual-scan). Measured:
    scan-stare holds; dual-scan holds for E^_a in (1, 10] only: below, the fit
    of eq. (47) misses U_opt by up to ~3 % (at small P_V), though the energy it
    costs stays within 0.1 %. The worst errors are printed.
    """
    worst = {"stare_u": 0.0, "stare_e": 0.0, "dual_u_low": 0.0, "dual_u_high": 0.0, "dual_e": 0.0}
    for ea_h in np.geomspace(0.01, 10, 301):
        exact = theory.eta_opt_stare(ea_h)
        fit = theory.eta_opt_stare_fit(ea_h)
        assert fit is not None
        worst["stare_u"] = max(worst["stare_u"], abs(math.sqrt(fit / exact) - 1))
        for p_v in np.linspace(0.1, 0.99, 30):
            e_a = ea_h * (1 - p_v)  # C = 1: E^_a = E_a / (C (1 - P_V)) at d_opt, tau = 1/2
            ratio = theory.stare_energy(fit, p_v, 1.0, e_a) / theory.stare_energy(
                exact, p_v, 1.0, e_a
            )
            worst["stare_e"] = max(worst["stare_e"], ratio - 1)
            ex_d = theory.eta_opt_dual(ea_h, p_v)
            fit_d = theory.eta_opt_dual_fit(ea_h, p_v)
            assert fit_d is not None
            key = "dual_u_high" if ea_h > 1 else "dual_u_low"
            worst[key] = max(worst[key], abs(math.sqrt(fit_d / ex_d) - 1))
            ratio = theory.dual_energy(fit_d, p_v, 1.0, e_a) / theory.dual_energy(
                ex_d, p_v, 1.0, e_a
            )
            worst["dual_e"] = max(worst["dual_e"], ratio - 1)
    with capsys.disabled():
        print(
            "\nworst relative error of the paper's fits:", {k: f"{v:.3%}" for k, v in worst.items()}
        )
    assert worst["stare_u"] < 0.01
    assert worst["stare_e"] < 1e-5
    assert worst["dual_u_high"] < 0.01
    assert worst["dual_e"] < 1e-3
    assert theory.eta_opt_stare_fit(0.005) is None and theory.eta_opt_dual_fit(20.0, 0.5) is None


def test_table1_medium() -> None:
    """d_opt = 32 urad (Fig. 6); E_M and E~_M of the order of 100 J (Figs. 4, 9)."""
    scen = load_scenario(MEDIUM)
    out = theory.predict(scen)
    assert round(out["optimum"]["spiral_pitch_rad"] * 1e6) == 32
    assert 50 < out["scan_stare"]["energy_J"] < 200
    assert 50 < out["dual_scan"]["energy_J"] < 200
    # dual-scan time is about half the scan-stare time (Sec. 5)
    ratio = out["dual_scan"]["time_s"] / out["scan_stare"]["time_s"]
    assert 0.4 < ratio < 0.6
    weak = theory.predict(load_scenario(WEAK))
    # weaker turbulence (larger gamma) needs less power: E scales as 1/gamma
    assert weak["scan_stare"]["energy_J"] < out["scan_stare"]["energy_J"]


def test_numeric_optimum_agrees_with_analytic() -> None:
    scen = load_scenario(MEDIUM)
    res = theory.optimize_numeric(scen)
    for key in ("scan_stare", "dual_scan"):
        n = res["numeric"][key]
        assert abs(n["energy_rel_diff"]) < 1e-6
        assert abs(n["pitch_rel_diff"]) < 1e-3
        assert abs(n["coverage_diff"]) < 1e-6
        assert abs(n["fou_rel_diff"]) < 1e-3


@pytest.mark.parametrize("mode", ["scan-stare", "dual-scan"])
def test_overlap_beyond_half_costs_power_without_gain(mode: str) -> None:
    """tau in (1/2, 1]: P_SNR = min(2 tau, 1) = 1 while eq. (7) keeps rising with tau,
    so the energy rises with tau there and tau_opt = 1/2 stays the optimum."""
    scen = load_scenario(MEDIUM)
    d = scen.pitch
    energies = [_energy(scen, mode, coverage=t, pitch=d) for t in (0.5, 0.6, 0.8, 1.0)]
    assert all(b > a for a, b in itertools.pairwise(energies))
    over = scen.with_overrides({"scan.coverage_factor": 0.8})
    pred = theory.predict(over)
    assert pred["P_SNR"] == 1.0
    b = link_budget(over)
    assert pred["transmit_power_W"] == pytest.approx(
        b.transmit_power(over.divergence, over.vibration_std, d, 0.8), rel=1e-15
    )


def test_prediction_is_frozen_and_reads_as_its_dict() -> None:
    """``predict`` gives a frozen dataclass; ``to_dict()`` and indexing give the nested dicts."""
    scen = load_scenario(MEDIUM)
    pred = theory.predict(scen)
    d = pred.to_dict()
    assert list(d) == [
        "transmit_power_W",
        "P_U",
        "P_SNR",
        "P_R",
        "P_S",
        "scan_stare",
        "dual_scan",
        "optimum",
        "epsilon",
        "field_duration_s",
        "field_duration_exact_s",
    ]
    assert d["scan_stare"] == {
        "energy_J": pred.scan_stare.energy_J,
        "time_s": pred.scan_stare.time_s,
    }
    assert list(d["dual_scan"]) == ["energy_J", "time_s", "P_S"]
    assert pred["scan_stare"]["energy_J"] == pred.scan_stare.energy_J
    assert pred["optimum"] == theory.optimum(scen)
    with pytest.raises(AttributeError):
        pred.P_U = 0.0  # type: ignore[misc]


def test_field_duration_paper_and_exact() -> None:
    """``field_duration_s`` is the paper's pi U^2/(v d); ``field_duration_exact_s`` is the
    arc-length duration the engine runs a field for, a little longer."""
    from acqsim.engine.config import EngineConfig

    scen = load_scenario(MEDIUM)
    pred = theory.predict(scen)
    assert pred.field_duration_s == math.pi * scen.fou**2 / (scen.speed * scen.pitch)
    assert pred.field_duration_exact_s == EngineConfig.from_scenario(scen).field_duration_s
    assert 0 < pred.field_duration_exact_s / pred.field_duration_s - 1 < 1e-4


def test_brent_root_is_scipys_brentq_float_for_float() -> None:
    """theory._brentq (no SciPy import at start-up) follows scipy.optimize.brentq exactly."""
    import math

    import numpy as np
    from scipy import optimize

    from acqsim.theory import _brentq

    rng = np.random.default_rng(17)
    for ea_h in np.concatenate([10.0 ** rng.uniform(-6, 3, 400), [1e-12, 0.5, 1.0, 10.0]]):
        ea = float(ea_h)

        def f(eta: float, ea: float = ea) -> float:
            return math.expm1(eta) - eta - ea

        hi = math.log1p(ea) + 5.0
        ours = _brentq(f, 0.0, hi, xtol=1e-15, rtol=1e-15)
        assert ours == optimize.brentq(f, 0.0, hi, xtol=1e-15, rtol=1e-15, maxiter=500)
        for p_v in (0.3, 0.9, 0.99):

            def g(eta: float, ea: float = ea, p_v: float = p_v) -> float:
                return (
                    math.exp(eta) * (2 - p_v)
                    - 2 * (eta - p_v * eta + ea + 1)
                    + p_v * math.exp(-eta)
                )

            hi2 = min(ea + 1.0, math.log(2 * ea + 2) + 1.0)
            while g(hi2) <= 0.0:
                hi2 += 1.0
            ref = optimize.brentq(g, 0.0, hi2, xtol=1e-15, rtol=1e-15, maxiter=500)
            assert _brentq(g, 0.0, hi2, xtol=1e-15, rtol=1e-15) == ref
    # polynomial with an interior root, both bracket orders
    for a, b in ((0.0, 3.0), (3.0, 0.0), (-2.0, 1.7)):
        h = lambda x: x**3 - 2.0 * x - 1.0  # noqa: E731
        if h(a) * h(b) < 0:
            assert _brentq(h, a, b, 1e-14, 1e-14) == optimize.brentq(
                h, a, b, xtol=1e-14, rtol=1e-14
            )
    with pytest.raises(ValueError, match="different signs"):
        _brentq(lambda x: x * x + 1.0, -1.0, 1.0, 1e-12, 1e-12)
