"""Initial pointing error beyond the Rayleigh law: per-axis std and bias (acqsim.physics.pointing).

P_U, E[rho^2; rho <= U] and int F^2 against independent integrations (mpmath in
polar coordinates, the noncentral chi-square law of |offset|^2 for a biased
isotropic error), the general energies against the closed forms in the
Rayleigh case, the scenario keys, and the engine's fields against P_U.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from scipy import integrate, stats

from acqsim import theory
from acqsim.engine.config import EngineConfig
from acqsim.engine.mission import simulate_trial
from acqsim.physics.pointing import FouMoments, OffsetLaw, draw_offset, fou_moments, offset_cdf
from acqsim.scenario.model import load_scenario
from acqsim.scenario.schema import ScenarioError
from reliability_helpers import MEDIUM, fast_scenario

MRAD = 1e-3
LAWS = [
    OffsetLaw(1.0 * MRAD, 1.0 * MRAD, 0.4 * MRAD, -0.3 * MRAD),  # biased isotropic
    OffsetLaw(1.3 * MRAD, 0.6 * MRAD),  # anisotropic
    OffsetLaw(1.2 * MRAD, 0.7 * MRAD, 0.5 * MRAD, 0.2 * MRAD),  # both
    OffsetLaw(0.3 * MRAD, 0.3 * MRAD, 2.0 * MRAD, 0.0),  # bias far outside U
]
FOU = 1.3 * MRAD


def _polar(law: OffsetLaw, fou: float, power: int) -> float:
    """int_{rho <= U} rho^power f(x, y) dA by scipy.dblquad in polar coordinates."""

    def f(t: float, r: float) -> float:
        x, y = r * math.cos(t), r * math.sin(t)
        zx, zy = (x - law.bias_x) / law.std_x, (y - law.bias_y) / law.std_y
        return (
            math.exp(-0.5 * (zx * zx + zy * zy))
            / (2 * math.pi * law.std_x * law.std_y)
            * r ** (power + 1)
        )

    val, _ = integrate.dblquad(f, 0.0, fou, 0.0, 2 * math.pi, epsabs=0.0, epsrel=1e-13)
    return float(val)


def _mp_polar(law: OffsetLaw, fou: float, power: int) -> float:
    """The same integral by mpmath (tanh-sinh, 20 digits)."""
    mpmath.mp.dps = 20
    sx, sy, bx, by = (mpmath.mpf(v) for v in (law.std_x, law.std_y, law.bias_x, law.bias_y))

    def f(r: mpmath.mpf, t: mpmath.mpf) -> mpmath.mpf:
        x, y = r * mpmath.cos(t), r * mpmath.sin(t)
        dens = mpmath.exp(-((x - bx) ** 2) / (2 * sx**2) - (y - by) ** 2 / (2 * sy**2))
        return dens / (2 * mpmath.pi * sx * sy) * r ** (power + 1)

    return float(mpmath.quad(f, [0, mpmath.mpf(fou)], [0, mpmath.pi, 2 * mpmath.pi]))


@pytest.mark.parametrize("law", LAWS)
def test_p_u_and_second_moment_against_polar_integration(law: OffsetLaw) -> None:
    mom = fou_moments(law, FOU)
    assert abs(mom.p_u - _polar(law, FOU, 0)) < 1e-9
    assert mom.m2 == pytest.approx(_polar(law, FOU, 2), rel=1e-9)


@pytest.mark.slow
def test_p_u_against_mpmath() -> None:
    law = LAWS[2]  # anisotropic and biased (about 1 min)
    mom = fou_moments(law, FOU)
    assert abs(mom.p_u - _mp_polar(law, FOU, 0)) < 1e-9


@pytest.mark.parametrize("bias_mrad", [(0.4, -0.3), (1.5, 0.0), (0.0, 0.05)])
def test_biased_isotropic_against_noncentral_chi2(bias_mrad: tuple[float, float]) -> None:
    """|offset|^2 / s^2 is noncentral chi-square, 2 degrees of freedom, lambda = |b|^2/s^2
    (P_U is a Marcum Q-function); F(t) from scipy.stats.ncx2 gives int F^2 independently."""
    s = 0.9 * MRAD
    law = OffsetLaw(s, s, bias_mrad[0] * MRAD, bias_mrad[1] * MRAD)
    lam = (law.bias_x**2 + law.bias_y**2) / s**2
    mom = fou_moments(law, FOU)
    assert abs(mom.p_u - stats.ncx2.cdf(FOU**2 / s**2, 2, lam)) < 1e-9
    for r in (0.1 * MRAD, 0.7 * MRAD, 2.5 * MRAD):
        assert abs(offset_cdf(law, r) - stats.ncx2.cdf(r**2 / s**2, 2, lam)) < 1e-9
    f2, _ = integrate.quad(
        lambda t: stats.ncx2.cdf(t / s**2, 2, lam) ** 2, 0.0, FOU**2, epsabs=0, epsrel=1e-12
    )
    assert mom.f2 == pytest.approx(f2, rel=1e-9)


def test_rayleigh_closed_forms_equal_the_integrals() -> None:
    """The Rayleigh branch (closed forms) and the numerical path agree to 1e-12."""
    law = OffsetLaw(MRAD, MRAD)
    closed = fou_moments(law, FOU)
    # the same law, nudged off the Rayleigh branch by 1e-15 in std_y
    nudged = fou_moments(OffsetLaw(MRAD, MRAD * (1 + 1e-15)), FOU)
    assert nudged.p_u == pytest.approx(closed.p_u, rel=1e-12)
    assert nudged.m2 == pytest.approx(closed.m2, rel=1e-12)
    assert nudged.f2 == pytest.approx(closed.f2, rel=1e-11)


def test_general_energies_reproduce_the_closed_forms() -> None:
    """stare_energy_general and dual_energy_general with Rayleigh moments are eqs. (19), (34)."""
    sc = load_scenario(MEDIUM)
    pt = theory.model_point(sc)
    assert pt.moments is None  # the isotropic scenario keeps the closed forms exactly
    mom = fou_moments(OffsetLaw(sc.kappa, sc.kappa * (1 + 1e-15)), sc.fou)
    general = theory.ModelPoint(**{**pt.__dict__, "moments": mom, "kappa": sc.kappa})
    for name in ("stare_energy_J", "stare_time_s", "dual_energy_J", "dual_time_s"):
        assert getattr(general, name) == pytest.approx(getattr(pt, name), rel=1e-12), name
    # and the exact closed-form moments through the general formulas: 1e-13
    exact = fou_moments(OffsetLaw(sc.kappa, sc.kappa), sc.fou)
    k = pt.energy_scale_J / (2 * sc.kappa**2)
    assert theory.stare_energy_general(exact, pt.p_r, k, 1.0) == pytest.approx(
        pt.stare_energy_J, rel=1e-13
    )
    assert theory.dual_energy_general(exact, pt.p_r, k, 1.0) == pytest.approx(
        pt.dual_energy_J, rel=1e-13
    )


def test_scenario_keys() -> None:
    sc = load_scenario(
        MEDIUM,
        [
            "pointing.initial_error_std_x_mrad=1.2",
            "pointing.initial_error_std_y_mrad=0.8",
            "pointing.bias_x_mrad=0.3",
        ],
    )
    assert sc.pointing_error == pytest.approx((1.2e-3, 0.8e-3, 0.3e-3, 0.0))
    assert sc.kappa == pytest.approx(math.sqrt((1.2e-3**2 + 0.8e-3**2) / 2))
    pred = theory.predict(sc)
    law = OffsetLaw(1.2e-3, 0.8e-3, 0.3e-3, 0.0)
    assert pred["P_U"] == pytest.approx(offset_cdf(law, sc.fou), rel=1e-14)
    assert "numeric minimum over U" in pred["optimum"]["method"]
    # the numeric optimum is a minimum of E_M over U
    u = pred["optimum"]["scan_stare"]["fou_rad"]
    d = pred["optimum"]["spiral_pitch_rad"]
    e = [
        theory.model_point(sc, pitch=d, coverage=0.5, fou=u * f).stare_energy_J
        for f in (0.97, 1, 1.03)
    ]
    assert e[1] < e[0] and e[1] < e[2]
    iso = load_scenario(MEDIUM)
    assert (
        iso.pointing_error == (1e-3, 1e-3, 0.0, 0.0)
        and "method" not in theory.predict(iso)["optimum"]
    )


@pytest.mark.parametrize(
    ("overrides", "key", "what"),
    [
        (["pointing.initial_error_std_x_mrad=1"], "initial_error_std_y_mrad", "go together"),
        (["pointing.initial_error_std_y_mrad=1"], "initial_error_std_x_mrad", "go together"),
        (["pointing.initial_error_std_x_mrad=0"], "initial_error_std_x_mrad", "must be > 0"),
        (["pointing.bias_x_mrad=inf"], "bias_x_mrad", "finite"),
    ],
)
def test_scenario_key_errors(overrides: list[str], key: str, what: str) -> None:
    with pytest.raises(ScenarioError, match=f"pointing.{key}: .*{what}"):
        load_scenario(MEDIUM, overrides)


def test_both_forms_given_is_an_error(tmp_path: object) -> None:
    from pathlib import Path

    text = (
        Path(MEDIUM)
        .read_text()
        .replace(
            "initial_error_std_mrad = 1.0",
            "initial_error_std_mrad = 1.0\ninitial_error_std_x_mrad = 1.0\ninitial_error_std_y_mrad = 1.0",
        )
    )
    path = Path(str(tmp_path)) / "both.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=r"give either initial_error_std_mrad or .* not both"):
        load_scenario(path)


def test_draw_moments() -> None:
    # 40 000 draws: the mean per axis within 4 SE (s/200), the variances within 4 SE (2.8 %/4)
    law = (1.2e-3, 0.7e-3, 0.5e-3, -0.2e-3)
    rng = np.random.default_rng(12)
    xy = np.array([draw_offset(rng, *law) for _ in range(40_000)])
    x, y = xy[:, 0] * np.cos(xy[:, 1]), xy[:, 0] * np.sin(xy[:, 1])
    n = x.size
    assert abs(x.mean() - law[2]) < 4 * law[0] / math.sqrt(n)
    assert abs(y.mean() - law[3]) < 4 * law[1] / math.sqrt(n)
    assert abs(x.var() / law[0] ** 2 - 1) < 4 * math.sqrt(2 / n)
    assert abs(y.var() / law[1] ** 2 - 1) < 4 * math.sqrt(2 / n)
    assert np.all((xy[:, 1] >= 0) & (xy[:, 1] < 2 * math.pi))


@pytest.mark.slow
def test_simulated_fields_inside_u_match_p_u() -> None:
    """The engine's fraction of fields with the receiver inside U against P_U.

    Whether a trial goes on to field j depends only on fields before j, so by
    Wald's identity E[fields inside] = P_U E[fields]: the ratio of the sums is a
    consistent estimate of P_U, with the delta-method SE over trials. 300 trials of
    the fast Table-1 variant (U = 0.3 mrad) with s_x = 0.3, s_y = 0.15 mrad and a
    bias (0.1, -0.05) mrad; seed fixed; bound 3 SE.
    """
    sc = fast_scenario(
        "pointing.initial_error_std_x_mrad=0.3",
        "pointing.initial_error_std_y_mrad=0.15",
        "pointing.bias_x_mrad=0.1",
        "pointing.bias_y_mrad=-0.05",
    )
    cfg = EngineConfig.from_scenario(sc, seed=5)
    res = [simulate_trial(cfg, t) for t in range(300)]
    inside = np.array([r.fov_fields for r in res], dtype=float)
    fields = np.array([r.fields for r in res], dtype=float)
    p_hat = inside.sum() / fields.sum()
    resid = inside - p_hat * fields
    se = math.sqrt(np.sum(resid**2) / (len(res) * (len(res) - 1))) / fields.mean()
    p_u = theory.predict(sc)["P_U"]
    print(f"P_U {p_u:.4f}, simulated {p_hat:.4f} +- {se:.4f} ({int(fields.sum())} fields)")
    assert abs(p_hat - p_u) < 3 * se
    assert isinstance(fou_moments(sc.pointing_law, sc.fou), FouMoments)
