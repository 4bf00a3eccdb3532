"""Synthesis invariants: stability, an independently verified norm within gamma,
the optimum the numerics notes measured, and typed failures."""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest
import yaml
from scipy import linalg
from typer.testing import CliRunner

from sea_hinf.cli import app
from sea_hinf.errors import AssumptionError, InfeasibleError
from sea_hinf.loading import load_spec, spec_from_data
from sea_hinf.lti import Lti, lower_lft
from sea_hinf.pipeline import design
from sea_hinf.plant import build_generalized_plant
from sea_hinf.synthesis import (
    Verdict,
    balance_states,
    check_assumptions,
    peak_gain,
    search,
    synthesize,
)
from sea_hinf.synthesis.certificate import _error_bound, _lyapunov, check_gamma
from sea_hinf.synthesis.formulations import find_position_sensors, select_sensors
from tests.conftest import SPECS, paper_spec, spec_with

# Optimal gamma at sensor noise 1e-6 m: ../shared/numerics.md, section 1, measured
# independently of this code (relative bisection tolerance 1e-4).
NUMERICS_OPTIMUM = {300: 0.104, 3000: 0.509, 4500: 0.701}


def test_closed_loop_stable_and_norm_within_gamma(paper_case):
    syn = paper_case.synthesis
    assert syn.closed_loop.is_stable()
    assert paper_case.evaluation.loop.is_stable()
    # Independent check with python-control (its own frequency-domain call path).
    independent = control.linfnorm(syn.closed_loop.to_control())[0]
    assert independent == pytest.approx(syn.norm, rel=1e-6)
    assert independent <= syn.gamma_design * (1 + 1e-9)
    assert syn.gamma_lower <= syn.gamma_upper <= syn.gamma_design


def test_norm_on_dense_grid_never_exceeds_reported_norm(paper_case):
    syn = paper_case.synthesis
    omega = np.logspace(-2, 6, 2000)
    peak = max(np.linalg.norm(g, 2) for g in syn.closed_loop.freqresp(omega))
    assert peak <= syn.norm * (1 + 1e-6)
    assert peak >= syn.norm * 0.95  # the grid finds (nearly) the same peak


@pytest.mark.parametrize("k_des", sorted(NUMERICS_OPTIMUM))
def test_optimum_matches_numerics_notes(k_des):
    from tests.conftest import paper_design

    syn = paper_design(k_des).synthesis
    assert syn.gamma_upper == pytest.approx(NUMERICS_OPTIMUM[k_des], rel=0.01)
    # The bisection converged: the largest gamma not achieved lies within the tolerance.
    # The lower end is a failed gamma that the Riccati conditions certify infeasible
    # (issue 26: refusals alone were no certificate). It is tight to 1e-3 on k_des 3000
    # and 4500; on 300 rho(X Y) is within its error bound (X near 4e3, Y near 0.04) there,
    # and the lower end rests on X indefinite at 0.995 times the optimum.
    failed = max(a.gamma for a in syn.attempts if not a.achieved and a.gamma < syn.gamma_upper)
    assert syn.gamma_upper - failed <= 1e-4 * syn.gamma_upper
    assert 0 < syn.gamma_lower <= failed and "Riccati conditions" in syn.lower_evidence
    gap = 5e-3 if k_des == 300 else 1e-3
    assert syn.gamma_upper - syn.gamma_lower <= gap * syn.gamma_upper
    assert check_gamma(paper_design(k_des).plant, syn.gamma_lower).status == "infeasible"
    assert syn.gamma_design == pytest.approx(syn.gamma_upper * 1.01, rel=1e-9)


def test_controller_is_seventh_order_from_two_measurements(paper_case):
    K = paper_case.controller
    assert K.order == 7
    assert K.inputs == ("y_motor_position", "y_link_position")
    assert K.outputs == ("u",)


def test_smaller_noise_gives_closer_matching():
    loose = synthesize(*_problem(spec_with(synthesis={"sensor_noise": 1e-5})))
    tight = synthesize(*_problem(spec_with(synthesis={"sensor_noise": 1e-7})))
    assert tight.gamma_upper < loose.gamma_upper


def test_balancing_uses_powers_of_two():
    plant = build_generalized_plant(paper_spec(3000))
    scales = balance_states(plant.system)
    np.testing.assert_array_equal(np.log2(scales), np.round(np.log2(scales)))


@pytest.mark.parametrize(
    ("sense", "message"),
    [
        (["link_velocity"], "sensors cannot see the mode"),
        (["motor_velocity", "link_velocity"], "sensors cannot see the mode"),
    ],
)
def test_undetectable_sensor_sets_are_explained(sense, message):
    spec = spec_with(weights={"sense": sense})
    with pytest.raises(AssumptionError, match=message) as info:
        synthesize(*_problem(spec))
    assert "weights.sense" in info.value.hint


@pytest.mark.parametrize(
    ("sections", "message"),
    [  # the rigid-body mode of an SEA without damping is defective: computed 8.9e-7 j
        ({"actuator": {"motor_damping": 0.0}, "weights": {"sense": ["spring_deflection"]}},
         "cannot see the mode at s = 0 (the rigid-body mode: the whole actuator moving as one)"),
        ({"weights": {"error": {"cutoff": 1e-12}}},
         "the mode at s = 0, a motion of mostly werr_x0, belongs to a weight or the target"),
    ],
)  # fmt: skip
def test_a_mode_at_zero_is_named_as_such(sections, message):
    with pytest.raises(AssumptionError) as info:
        synthesize(*_problem(spec_with(3000, **sections)))
    assert message in info.value.message


def test_infeasible_range_is_reported():
    spec = spec_with(synthesis={"gamma_min": 1e-6, "gamma_max": 1e-3})
    with pytest.raises(InfeasibleError, match=r"no controller achieves gamma <= 0\.001") as info:
        synthesize(*_problem(spec))
    assert "weights.error" in info.value.hint
    assert "refused by SB10FD in every formulation" in info.value.message
    assert "certificates tried: controller of the 10x noisier problem" in info.value.message


def test_search_records_every_attempt():
    syn = synthesize(*_problem(paper_spec(300)))
    assert syn.attempts[-1].verdict == "achieved"
    assert all(a.norm <= a.gamma for a in syn.attempts if a.verdict == "achieved")
    assert len(syn.attempts) < 40


@pytest.mark.parametrize(("k_des", "optimum_at_1e8"), [(300, 0.104), (3000, 0.449)])
def test_tiny_noise_is_solved_with_scaled_measurements(k_des, optimum_at_1e8):
    # At 1e-9 m SB10FD on the balanced plant refuses gammas far above the optimum (k300:
    # every gamma up to 7.09); with the measurements scaled to unit noise it solves.
    syn = synthesize(*_problem(spec_with(k_des, synthesis={"sensor_noise": 1e-9})))
    assert syn.closed_loop.is_stable() and syn.norm <= syn.gamma_design
    assert syn.norm <= optimum_at_1e8 * 1.02  # less noise cannot need a larger gamma
    assert syn.gamma_lower <= syn.gamma_upper <= syn.norm * (1 + 1e-9)
    assert syn.cross_check.norm >= syn.gamma_lower


def test_cross_check_agrees_at_default_noise(paper_case):
    check = paper_case.synthesis.cross_check
    assert check.consistent and check.noise_factor == 10
    assert check.norm >= paper_case.synthesis.gamma_lower


def _problem(spec):
    return build_generalized_plant(spec), spec.synthesis


# Constructed specs that cannot give a controller: each must name the cause and a change
# that would help, exit with code 1 through the CLI, and write nothing.
NUMERICAL_FAILURES = [
    # (sections changed in the k_des 3000 spec, message fragment, hint fragment)
    ({"weights": {"sense": ["spring_deflection"]}}, "sensors cannot see the mode", "weights.sense"),
    ({"actuator": {"link_mass": 1e-11}}, "motor force cannot stabilize the mode", "link_damping"),
    ({"weights": {"error": {"cutoff": 1e-12}}}, "belongs to a weight or the target", "cutoff"),
    ({"weights": {"control": 1e-12}}, "X-Riccati", "raise weights.control"),
    ({"synthesis": {"gamma_max": 1e-3}}, "gamma <= 0.001", "raise synthesis.gamma_max"),
]  # fmt: skip


@pytest.mark.parametrize(("sections", "message", "hint"), NUMERICAL_FAILURES)
def test_numerical_failures_are_explained_through_the_cli(tmp_path, sections, message, hint):
    spec = tmp_path / "case.yaml"
    spec.write_text(yaml.safe_dump({**spec_with(3000, **sections).echo(), "name": "case"}))
    result = CliRunner().invoke(app, ["synth", str(spec), "--out", str(tmp_path / "out")])
    assert result.exit_code == 1, result.output
    assert message in result.output and "hint:" in result.output
    assert hint in result.output.split("hint:")[1]
    assert "Traceback" not in result.output
    assert not (tmp_path / "out" / "case").exists()


def test_uncontrollable_plant_is_explained():
    plant = build_generalized_plant(paper_spec(3000))
    sys = plant.system
    B = sys.B.copy()
    B[:, -1] = 0.0  # a motor that pushes nothing
    blind = dataclasses.replace(plant, system=dataclasses.replace(sys, B=B))
    with pytest.raises(AssumptionError, match="motor force cannot stabilize the mode at s = "):
        check_assumptions(blind)


def test_tiny_actuator_in_si_units_still_synthesizes():
    # A 10 mg actuator: the plain rank test on the raw matrices called it uncontrollable.
    result = synthesize(*_problem(spec_with(actuator={"link_mass": 1e-5, "motor_mass": 1e-5})))
    assert result.closed_loop.is_stable() and result.norm <= result.gamma_design


def test_nothing_unverified_is_returned(monkeypatch):
    monkeypatch.setattr(search, "hinf_norm", lambda system: np.inf)
    with pytest.raises(InfeasibleError, match="exceeds gamma"):
        synthesize(*_problem(paper_spec(300)))


# --- H-infinity norm against a dense grid on badly scaled systems -------------------------


def _badly_scaled_system(seed: int) -> tuple[Lti, Lti]:
    """A random stable system with lightly damped modes, and the same in bad coordinates."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 4))
    blocks = []
    for _ in range(k):
        w, zeta = 10 ** rng.uniform(-2, 3), 10 ** rng.uniform(-3, -0.5)
        blocks.append(np.array([[-zeta * w, w], [-w, -zeta * w]]))
    if rng.random() < 0.5:
        blocks.append(np.array([[-(10 ** rng.uniform(-2, 2))]]))
    n = sum(len(b) for b in blocks)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    m, p = (int(v) for v in rng.integers(1, 4, 2))
    A = Q @ linalg.block_diag(*blocks) @ Q.T
    D = rng.standard_normal((p, m)) * rng.integers(0, 2)
    base = Lti(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), D)
    return base, base.similar(np.diag(10 ** rng.uniform(-4, 4, n)))


def _sigma_max(system: Lti, omega: float) -> float:
    return float(np.linalg.norm(system.freqresp(np.array([omega]))[0], 2))


def _grid_peak(system: Lti) -> float:
    """The largest singular value's peak on a dense grid, refined by golden search."""
    omega = np.concatenate([[0.0], np.logspace(-4, 5, 1500)])
    gains = [np.linalg.norm(g, 2) for g in system.freqresp(omega)]
    i = int(np.argmax(gains))
    lo, hi = np.log10(omega[max(i - 1, 1)]), np.log10(omega[min(i + 1, len(omega) - 1)])
    ratio = (np.sqrt(5) - 1) / 2
    for _ in range(40):
        a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if _sigma_max(system, 10**a) < _sigma_max(system, 10**b):
            lo = a
        else:
            hi = b
    return max(gains[i], _sigma_max(system, 10 ** (0.5 * (lo + hi))))


def _grid_norm(loop: Lti, omega: float | None = None) -> float:
    """A lower bound on a closed loop's norm: its grid peak, and its gain at ``omega``.

    Evaluated on an exactly (powers of two) balanced realization: on the raw one, the
    resolvent solves lost every digit (a 0.446 loop read as 880).
    """
    balanced = loop.similar(np.diag(balance_states(loop)))
    return max(_grid_peak(balanced), _sigma_max(balanced, omega) if omega is not None else 0)


def _exact_gain(system: Lti, omega: float) -> float:
    """The largest singular value at ``omega`` in 40-digit arithmetic (mpmath)."""
    mpmath = pytest.importorskip("mpmath")  # installed with the venv, not a declared dependency
    mpmath.mp.dps = 40
    n = system.order
    resolvent = mpmath.matrix(n, n)
    for i in range(n):
        for j in range(n):
            resolvent[i, j] = (1j * omega if i == j else 0) - mpmath.mpf(system.A[i, j])
    B, C, D = (mpmath.matrix(x.tolist()) for x in (system.B, system.C, system.D))
    return float(max(mpmath.svd_c(C * (mpmath.inverse(resolvent) * B) + D, compute_uv=False)))


def _check_norm_against_grid(seed: int) -> None:
    base, scaled = _badly_scaled_system(seed)
    norm, omega = peak_gain(scaled)
    # Two lower bounds on the true norm, both on the well-scaled realization.
    bound = max(_grid_peak(base), _sigma_max(base, omega))
    assert norm >= bound * (1 - 1e-6), (seed, norm, bound)
    assert norm <= bound * (1 + 1e-6), (seed, norm, bound)


@pytest.mark.parametrize("seed", [7, 52, 44, 5, 39, 0])
def test_norm_of_badly_scaled_systems_matches_grid(seed):
    # Unequilibrated, AB13DD was off by -62 %, +11 %, +6.6 %, +0.2 %, -0.08 % on the
    # first five (13 of the 67 of the oracle family beyond 1e-6).
    _check_norm_against_grid(seed)


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(67))
def test_norm_of_badly_scaled_family_matches_grid(seed):
    _check_norm_against_grid(seed)


# --- The bracket and infeasibility against independent certificates -----------------------

PAPER_DATA = yaml.safe_load((SPECS / "paper-k3000.yaml").read_text())
POSITIONS = ["motor_position", "link_position"]
SENSORS = ["motor_position", "motor_velocity", "link_position", "link_velocity"]


def _spec(sense, noise, **actuator):
    data = {**PAPER_DATA, "weights": {**PAPER_DATA["weights"], "sense": sense}}
    data["actuator"] = {**data["actuator"], **actuator}
    data["synthesis"] = {**data["synthesis"], "sensor_noise": noise}
    return spec_from_data(data)


def _random_spec(seed: int, min_sensors: int = 1):
    """A seeded random valid spec: the paper's actuator varied, 1 to 4 sensors (one a
    position), each with its own noise level between 1e-8 and 1e-5."""
    rng = np.random.default_rng(seed)
    while True:
        sense = [s for s in SENSORS if rng.random() < 0.6]
        if len(sense) >= min_sensors and set(sense) & set(POSITIONS):
            break
    noise = [float(10 ** rng.uniform(-8, -5)) for _ in sense]
    actuator = {
        key: float(PAPER_DATA["actuator"][key] * 2 ** rng.uniform(-1, 1))
        for key in ("spring_stiffness", "motor_damping", "link_mass", "motor_mass")
    }
    return _spec(sense, noise, **actuator)


def _certificate_norm(plant, controller, keep=None):
    """The dense-grid norm on ``plant`` of a controller (on the sensors ``keep``), or None."""
    p = plant.n_measurements
    keep = list(range(p)) if keep is None else keep
    B, D = np.zeros((controller.order, p)), np.zeros((1, p))
    B[:, keep], D[:, keep] = controller.B, controller.D
    padded = Lti(controller.A, B, controller.C, D, plant.measurements, plant.control)
    loop = lower_lft(plant.system, padded)
    return _grid_norm(loop) if loop.is_stable() else None


def _check_bracket(spec) -> None:
    """Every stabilizing controller found independently has a norm >= gamma_lower."""
    plant = build_generalized_plant(spec)
    syn = synthesize(plant, spec.synthesis)
    assert syn.closed_loop.is_stable()
    assert syn.gamma_lower <= syn.gamma_upper <= syn.norm <= syn.gamma_design
    omega = peak_gain(syn.closed_loop)[1]
    bound = _grid_norm(syn.closed_loop, omega)
    if not bound * (1 - 1e-6) <= syn.norm:  # double precision can be off by 1e-5 here
        bound = _exact_gain(syn.closed_loop, omega)  # (seed 24: 40 digits confirm AB13DD)
    # Never below the oracle; above it at most by 1e-5 (seed 29: AB13DD 1.9e-6 above the
    # gain at its own frequency, which 40-digit arithmetic confirms): conservative.
    assert bound * (1 - 1e-6) <= syn.norm <= bound * (1 + 1e-5)
    noisier = plant.with_noise(plant.noise * 10)
    other = synthesize(noisier, spec.synthesis).controller
    for norm in (_certificate_norm(plant, other), syn.norm):
        assert norm is None or syn.gamma_lower <= norm * (1 + 1e-6), (syn.lower_evidence, norm)


def _check_not_infeasible(spec) -> None:
    """A stabilizing positions-only controller exists, so the design must not fail."""
    sense, noise = spec.weights.sense, spec.synthesis.noise_levels(len(spec.weights.sense))
    keep = [i for i, s in enumerate(sense) if s in POSITIONS]
    sub = _spec([sense[i] for i in keep], [float(noise[i]) for i in keep],
                **spec.actuator.model_dump())  # fmt: skip
    certificate = synthesize(build_generalized_plant(sub), sub.synthesis)
    plant = build_generalized_plant(spec)
    bound = _certificate_norm(plant, certificate.controller, keep)
    assert bound is not None  # the certificate stabilizes the full plant
    syn = synthesize(plant, spec.synthesis)
    assert syn.closed_loop.is_stable() and syn.gamma_lower <= bound * (1 + 1e-6)


SENSOR_CASES = [
    # (sensors, noise, bound): the paper's k3000 case; before the fix, the bracket's lower
    # end lay above a verified norm (first two), or the design was called infeasible.
    (["motor_position", "link_position", "link_velocity"], 1e-8, 0.446129),
    (["motor_position", "motor_velocity", "link_position"], 1e-7, 0.48711759),
    (SENSORS, 1e-8, 0.433391),
]


@pytest.mark.parametrize(("sense", "noise", "bound"), SENSOR_CASES)
def test_bracket_of_velocity_sensor_cases(sense, noise, bound):
    syn = design(_spec(sense, noise), analyze=False).synthesis
    assert syn.closed_loop.is_stable()
    # Within 1e-3 of the bound on every OpenBLAS kernel measured: the four-sensor case had
    # ended 2.2 % above it on Prescott and 16 % on Sandybridge before the search's retry.
    assert syn.gamma_lower <= syn.gamma_upper <= syn.norm <= bound * (1 + 1e-3)
    assert syn.lower_evidence and syn.upper_evidence


class _UnstableBelow(search._Search):
    """SB10FD whose first formulation returns a controller that does not stabilize (its
    output zeroed, so the loop is the bare SEA with its rigid-body pole) at every gamma below
    ``limit``: what the four-sensor case at 1e-8 m did far above its optimum on the
    Sandybridge kernels (0.5023 against a certified 0.4191)."""

    limit = 0.0

    def solve(self, gamma, scaled):
        Ak, Bk, Ck, Dk, rconds = super().solve(gamma, scaled)
        if scaled is self.formulations[0][1] and gamma < self.limit:
            return Ak, Bk, 0.0 * Ck, 0.0 * Dk, rconds
        return Ak, Bk, Ck, Dk, rconds


@pytest.mark.parametrize("factor", [1.1, 1.5])
def test_retry_finds_the_optimum_past_unstable_loops(factor):
    """A bisection stopped on unstable loops far above the certified lower end bisects
    again with every formulation, and ends within the retry's gap of the optimum (before,
    at the limit below which the first formulation failed)."""
    spec = paper_spec(3000)
    plant = build_generalized_plant(spec)
    optimum = synthesize(plant, spec.synthesis)
    sabotaged = _UnstableBelow(plant, spec.synthesis)
    sabotaged.limit = factor * optimum.gamma_upper
    result = search.run_search(sabotaged)
    assert any(a.verdict is Verdict.UNSTABLE for a in result.attempts)
    assert result.closed_loop.is_stable()
    assert result.gamma_lower <= min(result.gamma_upper, optimum.gamma_upper)
    assert result.gamma_upper <= optimum.gamma_upper * (1 + search.RETRY_GAP)
    assert result.gamma_lower >= optimum.gamma_lower * (1 - search.RETRY_GAP)
    bound = _grid_norm(result.closed_loop, peak_gain(result.closed_loop)[1])
    assert bound * (1 - 1e-6) <= result.norm <= bound * (1 + 1e-5)


def test_retry_keeps_the_certified_lower_end():
    """The transparent damper stops 10.7 % above its certified lower end and retries; the
    retry's failed gammas, undecided by the Riccati conditions, do not erase that end (it
    fell to 0 before the retry kept it)."""
    spec = load_spec(SPECS / "transparent-damper.yaml")
    syn = synthesize(build_generalized_plant(spec), spec.synthesis)
    assert syn.lower_evidence.startswith("Riccati conditions at gamma=")
    assert 0.85 * syn.gamma_upper <= syn.gamma_lower <= syn.gamma_upper <= syn.norm


@pytest.mark.parametrize("seed", [3, 14])
def test_bracket_of_random_specs(seed):
    # Before the fix: seed 3 was called infeasible, seed 14's bracket was [0.677, 0.650].
    _check_bracket(_random_spec(seed))


def test_three_sensor_random_spec_is_not_infeasible():
    # Before the fix: "no controller achieves gamma <= 1e+08".
    _check_not_infeasible(_random_spec(3, min_sensors=3))


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(40))
def test_bracket_of_random_family(seed):
    _check_bracket(_random_spec(seed))


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(20))
def test_many_sensors_are_never_falsely_infeasible(seed):
    _check_not_infeasible(_random_spec(seed, min_sensors=3))


LOWER_END_CASES = [
    # (k_des, sensors, noise, a verified norm below the end reported before): issue 26 item 6
    (3000, ["motor_position", "link_position", "link_velocity"], 1e-8, 0.424220),
    (3000, SENSORS, 1e-8, 0.424238),
    (4500, ["motor_position", "motor_velocity", "link_position"], 1e-8, 0.582008),
]


@pytest.mark.parametrize(("k_des", "sense", "noise", "achieved"), LOWER_END_CASES)
def test_a_refusal_is_no_lower_bound(k_des, sense, noise, achieved):
    """The lower end read 0.424456 (and 0.424492, 0.582324) while a stabilizing controller
    of norm 0.424220 (0.424238, 0.582008) exists: SB10FD's refusal was numerical. A lower
    end now needs the Riccati conditions to certify it."""
    spec = spec_with(k_des, weights={"sense": sense}, synthesis={"sensor_noise": noise})
    syn = design(spec, analyze=False).synthesis
    assert syn.gamma_lower <= achieved
    if syn.gamma_lower:
        assert "Riccati conditions" in syn.lower_evidence


def check_certificate(seed: int) -> None:
    """Oracle: the certificate never calls a gamma infeasible that a verified controller
    achieves, and the lower end it certifies lies below every verified norm."""
    spec = _random_spec(seed)
    result = design(spec, analyze=False)
    syn = result.synthesis
    for factor in (1.0, 1.001, 1.1, 2.0):
        assert check_gamma(result.plant, syn.norm * factor).status != "infeasible", seed
    assert syn.gamma_lower <= min(a.norm for a in syn.attempts if a.norm is not None)


# 103 and 149 (three sensors): the computed Y carried eigenvalues of -6.6e-8 and -1.6e-8
# within an error bound near 10, and "not positive semidefinite" contradicted a verified
# controller; the lower ends (0.4071, 0.3706) rested on it.
@pytest.mark.parametrize("seed", [*range(6), 103, 149])
def test_certificate_never_contradicts_a_verified_controller(seed):
    check_certificate(seed)


def test_riccati_error_bound_covers_a_perturbed_solution():
    """The first-order bound ||res|| / sep covers the true error of a perturbed solution of
    a Riccati equation solved independently (scipy's solve_continuous_are)."""
    rng = np.random.default_rng(4)
    n = 5
    A = rng.normal(size=(n, n)) - 3 * np.eye(n)
    B = rng.normal(size=(n, 2))
    C = rng.normal(size=(2, n))
    R, Q = B @ B.T, C.T @ C
    exact = linalg.solve_continuous_are(A, B, Q, np.eye(2))
    for size in (1e-9, 1e-6, 1e-4):
        error = rng.normal(size=(n, n))
        error = size * (error + error.T) / np.linalg.norm(error + error.T)
        X = exact + error
        residual = A.T @ X + X @ A - X @ R @ X + Q
        bound = _error_bound(_lyapunov(A - R @ X), np.linalg.norm(residual), 0.0)
        assert 0.99 * size <= bound <= 100 * size


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(100, 160))
def test_certificate_never_contradicts_a_verified_controller_oracle(seed):
    check_certificate(seed)


def test_the_sensor_subset_is_the_plant_built_with_those_sensors():
    """select_sensors (the certificate's positions-only plant) against the plant built from
    a spec with those sensors and their noise: the same transfer from every input to every
    output. It crashed (TypeError) since the plant's partitions became named, whenever
    SB10FD refused a plant with velocity sensors at every gamma (found by random specs)."""
    full = build_generalized_plant(_spec(SENSORS, [1e-6, 2e-6, 3e-6, 4e-6]))
    keep = find_position_sensors(full)
    assert [full.sensors[i] for i in keep] == ["motor_position", "link_position"]
    sub = select_sensors(full, keep)
    built = build_generalized_plant(_spec(POSITIONS, [1e-6, 3e-6]))
    assert (sub.exogenous, sub.control, sub.performance, sub.measurements) == (
        built.exogenous, built.control, built.performance, built.measurements)  # fmt: skip
    assert list(sub.noise) == list(built.noise) and sub.sensors == built.sensors
    omega = np.logspace(-1, 5, 40)
    np.testing.assert_allclose(sub.system.freqresp(omega), built.system.freqresp(omega),
                               rtol=1e-9, atol=1e-12)  # fmt: skip


def test_certify_tries_the_position_sensors_alone():
    """The certificates tried before calling a plant infeasible run (they crashed): the
    positions-only controller, padded with zero velocity gains, verified on the full plant."""
    spec = _spec(SENSORS, 1e-6)
    state = search._Search(build_generalized_plant(spec), spec.synthesis)
    state.certify()
    alone = [t for t in state.tried if "position sensors alone" in t]
    assert len(alone) == 1 and "norm " in alone[0], state.tried
