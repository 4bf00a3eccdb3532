"""Step simulation and metrics against closed-form responses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import linalg

from sea_hinf.loading import spec_from_data
from sea_hinf.lti import Lti
from sea_hinf.pipeline import design, design_baseline
from sea_hinf.plant import build_desired
from sea_hinf.settings import Simulation
from sea_hinf.simulate import BLOCK, _flow, iterate_states, measure_step, simulate_step
from tests.conftest import ACROSS_MACHINES, paper_design, paper_spec, spec_with


def first_order(tau: float, gain: float, names=("link_position",)) -> Lti:
    return Lti(np.array([[-1 / tau]]), np.array([[gain / tau]]), np.array([[1.0]]),
               np.zeros((1, 1)), ("F_ext",), names)  # fmt: skip


def test_step_is_exact_for_first_order():
    settings = Simulation(step=2.0, duration=0.05, samples=101)
    response = simulate_step(first_order(0.01, 3.0), settings)
    expected = 2.0 * 3.0 * (1 - np.exp(-response.time / 0.01))
    np.testing.assert_allclose(response.outputs[:, 0], expected, rtol=1e-12, atol=1e-15)


def test_second_order_overshoot_and_settling_match_formulas():
    wn, zeta = 100.0, 0.3
    A = np.array([[0, 1], [-(wn**2), -2 * zeta * wn]])
    loop = Lti(A, np.array([[0], [wn**2]]), np.array([[1.0, 0], [0, 0]]), np.zeros((2, 1)),
               ("F_ext",), ("link_position", "u"))  # fmt: skip
    settings = Simulation(duration=0.5, samples=50001)
    response = simulate_step(loop, settings)
    metrics = measure_step(
        loop,
        loop.select(["link_position"]),
        response,
        simulate_step(loop.select(["link_position"]), settings),
        10.0,
        0.02,
    )
    assert metrics.overshoot == pytest.approx(np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)),
                                              rel=1e-4)  # fmt: skip
    assert metrics.max_tracking_error == 0.0
    assert metrics.steady_state_error == pytest.approx(0.0, abs=1e-12)
    # 2 % settling of an underdamped second order: about 4 / (zeta wn), within a period.
    assert abs(metrics.settling_time - 4 / (zeta * wn)) < 2 * np.pi / wn


def test_metrics_of_a_slow_response_against_a_fast_model():
    settings = Simulation(duration=0.1, samples=10001)
    slow, fast = first_order(0.02, 1.0), first_order(0.001, 1.0, ("link_position_des",))
    loop = Lti(slow.A, slow.B, np.vstack([slow.C, [[0.0]]]), np.zeros((2, 1)),
               ("F_ext",), ("link_position", "u"))  # fmt: skip
    metrics = measure_step(loop, fast, simulate_step(loop, settings),
                           simulate_step(fast, settings), 1.0, 0.02)  # fmt: skip
    assert metrics.overshoot == 0.0
    assert metrics.settling_time == pytest.approx(0.02 * np.log(50), abs=2e-5)  # tau ln(1/2 %)
    assert 0.5 < metrics.max_tracking_error < 1.0
    short = Simulation(duration=0.05, samples=5001)
    unsettled = measure_step(loop, fast, simulate_step(loop, short),
                             simulate_step(fast, short), 1.0, 0.02)  # fmt: skip
    assert unsettled.settling_time is None


# --- Exact maxima and settling against an independent modal oracle ---------------------------


def modal_output(system: Lti, row: int, amplitude: float, t: np.ndarray) -> np.ndarray:
    """Step response of one output as the modal sum ``c x_inf + Re sum r_i e^(lambda_i t)``."""
    b = system.B[:, 0] * amplitude
    x_inf = -np.linalg.solve(system.A, b)
    lam, V = np.linalg.eig(system.A)
    residues = (system.C[row] @ V) * np.linalg.solve(V, -x_inf)
    out = np.empty(len(t))
    for chunk in range(0, len(t), 50_000):  # bounded memory
        tau = t[chunk : chunk + 50_000]
        out[chunk : chunk + 50_000] = (np.exp(np.outer(tau, lam)) @ residues).real
    return out + system.C[row] @ x_inf + system.D[row, 0] * amplitude


def random_modes(rng: np.random.Generator, count: int, low: float, high: float) -> np.ndarray:
    """Real block-diagonal A with ``count`` stable modes, magnitudes log-uniform in [low, high]."""
    blocks = []
    while sum(len(b) for b in blocks) < count:
        wn = np.exp(rng.uniform(np.log(low), np.log(high)))
        if count - sum(len(b) for b in blocks) >= 2 and rng.random() < 0.6:
            zeta = rng.uniform(0.05, 0.9)
            re, im = -zeta * wn, wn * np.sqrt(1 - zeta**2)
            blocks.append(np.array([[re, im], [-im, re]]))
        else:
            blocks.append(np.array([[-wn]]))
    return linalg.block_diag(*blocks)


def random_fast_loop(rng: np.random.Generator) -> tuple[Lti, Lti]:
    """A stable loop (link_position, u) with modes up to 3e4 rad/s, and a P_des-like model."""
    n = int(rng.integers(3, 8))
    T = rng.normal(size=(n, n)) + 3 * np.eye(n)
    A = T @ random_modes(rng, n, 30.0, 3e4) @ np.linalg.inv(T)
    B, C = rng.normal(size=(n, 1)), rng.normal(size=(2, n))
    C[0] *= -1 / (C[0] @ np.linalg.solve(A, B))[0]  # unit DC gain of q
    loop = Lti(A, B, C, np.zeros((2, 1)), ("F_ext",), ("link_position", "u"))
    wn = rng.uniform(50, 300)
    desired = Lti(np.array([[0, 1], [-(wn**2), -1.4 * wn]]), np.array([[0], [wn**2]]),
                  np.array([[1.0, 0]]), np.zeros((1, 1)), ("F_ext",),
                  ("link_position_des",))  # fmt: skip
    return loop, desired


def measure(loop: Lti, desired: Lti, settings: Simulation, band: float = 0.02):
    return measure_step(loop, desired, simulate_step(loop, settings),
                        simulate_step(desired, settings), 1.0, band)  # fmt: skip


def check_maxima_against_oracle(seed: int) -> None:
    rng = np.random.default_rng(seed)
    loop, desired = random_fast_loop(rng)
    settings = Simulation(duration=0.02, samples=201)  # dt = 0.1 ms, as in the paper specs
    metrics = measure(loop, desired, settings)
    t = np.linspace(0.0, 0.02, 200_001)  # 0.1 us: 3e-3 rad of the fastest mode
    q, u = modal_output(loop, 0, 1.0, t), modal_output(loop, 1, 1.0, t)
    q_des = modal_output(desired, 0, 1.0, t)
    within = np.max(np.abs(q - q_des)) / metrics.desired_deflection
    later = np.linspace(0.02, 2.0, 400_001)  # the slowest mode is 30 rad/s: gone by 2 s
    after = np.max(np.abs(modal_output(loop, 0, 1.0, later) - modal_output(desired, 0, 1.0, later)))
    after /= metrics.desired_deflection
    expected = {
        "peak_force": np.max(np.abs(u)),
        "max_tracking_error": max(within, metrics.error_after_run),
        "overshoot": max(0.0, np.max(q) - 1.0),
    }
    for name, value in expected.items():  # abs: a zero overshoot reads 1.7e-12 (seed 125)
        assert getattr(metrics, name) == pytest.approx(value, rel=1e-6, abs=1e-11), (seed, name)
    # the error after the run is sampled on doubling steps: never above the truth, close to
    # it. The oracle's own maximum is sampled every 5 us, (30 rad/s * 5 us)^2 / 2 = 1e-8 below
    # the truth at most for the slowest mode (seed 157: the metric 1.7e-8 above it)
    assert after * (1 - 1e-3) <= metrics.error_after_run <= after * (1 + 1e-7), seed


@pytest.mark.parametrize("seed", range(4))
def test_maxima_between_samples_match_a_fine_modal_grid(seed):
    check_maxima_against_oracle(seed)


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(100, 160))
def test_maxima_between_samples_match_a_fine_modal_grid_oracle(seed):
    check_maxima_against_oracle(seed)


def test_paper_k4500_peak_force_is_the_continuous_one():
    """Sampled at 0.1 ms it read 9.82894 N; the continuous peak is 9.84895 N at 1.25 ms."""
    loop = paper_design(4500).evaluation.loop
    t = np.linspace(0.0, 0.005, 500_001)
    expected = np.max(np.abs(modal_output(loop, loop.outputs.index("u"), 1.0, t)))
    assert paper_design(4500).evaluation.metrics.peak_force == pytest.approx(expected, rel=1e-6)
    assert expected == pytest.approx(9.84895, rel=ACROSS_MACHINES)  # 9.85114 on Haswell kernels


def slow_hump_loop(rng: np.random.Generator) -> tuple[Lti, float]:
    """q = fast settling part (DC 1) + a slow zero-DC hump that may leave the band late.

    Returns the loop and the hump's peak relative to the band.
    """
    fast = random_modes(rng, int(rng.integers(1, 4)), 50.0, 2e3)
    a, ratio = rng.uniform(0.5, 3.0), rng.uniform(2.0, 6.0)
    hump = np.array([[-a, 0.0], [0.0, -ratio * a]])
    A = linalg.block_diag(fast, hump)
    n = A.shape[0]
    B = np.ones((n, 1))
    c_fast = rng.normal(size=n - 2)
    c_fast /= -(c_fast @ np.linalg.solve(fast, np.ones(n - 2)))
    t_peak = np.log(ratio) / ((ratio - 1) * a)
    height = rng.uniform(0.3, 3.0) * 0.02
    shape = np.exp(-a * t_peak) - np.exp(-ratio * a * t_peak)
    k = height / shape  # hump k (e^{-a t} - e^{-ratio a t}) from states x = (1 - e^{-a t})/a ...
    C = np.zeros((2, n))
    C[0, : n - 2] = c_fast
    C[0, n - 2], C[0, n - 1] = -k * a, k * ratio * a  # -k a x1 + k r a x2 -> k (e^-at - e^-rat)
    loop = Lti(A, B, C, np.zeros((2, 1)), ("F_ext",), ("link_position", "u"))
    return loop, height / 0.02


def oracle_settling(loop: Lti, band: float, horizon: float, points: int) -> float:
    """Last time on a long fine modal grid at which q is outside the band (0 if never)."""
    t = np.linspace(0.0, horizon, points)
    outside = np.nonzero(np.abs(modal_output(loop, 0, 1.0, t) - 1.0) > band)[0]
    return float(t[outside[-1]]) if outside.size else 0.0


def check_settling_against_oracle(seed: int) -> None:
    rng = np.random.default_rng(seed)
    loop, _ = slow_hump_loop(rng)
    horizon = 60.0 / min(-loop.poles().real)
    truth = oracle_settling(loop, 0.02, horizon, 400_001)
    step = horizon / 400_000
    for duration in (0.05, 0.5, 2.0, 6.0):
        settings = Simulation(duration=duration, samples=max(101, int(duration * 1000) + 1))
        got = measure(loop, loop.select(["link_position"]), settings).settling_time
        if truth > duration:
            assert got is None, (seed, duration, truth, got)
        else:
            assert got == pytest.approx(truth, abs=2 * step), (seed, duration, truth, got)


@pytest.mark.parametrize("seed", range(4))
def test_settling_is_proven_or_none_against_a_long_modal_grid(seed):
    check_settling_against_oracle(seed)


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(100, 140))
def test_settling_is_proven_or_none_against_a_long_modal_grid_oracle(seed):
    check_settling_against_oracle(seed)


def test_ringing_baseline_cut_short_is_not_settled():
    """paper-k4500's baseline over 0.2559 s used to settle at 0.2559 s, ringing at 59 %."""
    spec = spec_with(4500, simulation={"duration": 0.2559, "samples": 2560})
    metrics = design_baseline(spec).evaluation.metrics
    assert metrics.settling_time is None


def test_iterated_states_follow_the_closed_form():
    """``x[k] = (I - Phi)^-1 (I - Phi^k) Gamma`` for ``x[k] = Phi x[k-1] + Gamma``, x[0] = 0."""
    rng = np.random.default_rng(3)
    phi = rng.normal(size=(5, 5))
    phi *= 0.9 / np.max(np.abs(np.linalg.eigvals(phi)))
    gamma = rng.normal(size=5)
    states = iterate_states(phi, gamma, 40)
    assert states.shape == (40, 5) and not states[0].any()
    inverse = np.linalg.inv(np.eye(5) - phi)
    for k in (1, 2, 7, 39):
        expected = inverse @ (np.eye(5) - np.linalg.matrix_power(phi, k)) @ gamma
        np.testing.assert_allclose(states[k], expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("order", [1, 2, 11, 14])
def test_iterated_states_are_the_plain_recurrence_bit_for_bit(order):
    """Written into the rows in place, the product is still ``np.dot(Phi, x) + Gamma``'s bits
    (the continuous step's rows, which the passive designs' cone programs read)."""
    rng = np.random.default_rng(order)
    phi = rng.normal(size=(order, order))
    phi *= 0.99 / np.max(np.abs(np.linalg.eigvals(phi)))
    gamma = rng.normal(size=order)
    x, plain = np.zeros(order), [np.zeros(order)]
    for _ in range(299):
        x = np.dot(phi, x) + gamma
        plain.append(x)
    assert iterate_states(phi, gamma, 300).tobytes() == np.array(plain).tobytes()
    assert iterate_states(phi, gamma, 0).shape == (0, order)


ITERATED = [(1, 0.99, 300), (2, 0.99, 64), (11, 0.99, 65), (14, 0.99999, 20000)]


@pytest.mark.parametrize(("order", "radius", "count"), ITERATED)
def test_iterated_states_in_blocks_are_the_plain_recurrence_to_rounding(order, radius, count):
    """In blocks of BLOCK samples the states are ``np.dot(Phi, x) + Gamma``'s, step by step,
    to rounding: also over 20,000 samples of a mode at radius 0.99999 (a 50 kHz loop's
    slowest), where an error that grew with the blocks would show; and at block edges."""
    rng = np.random.default_rng(order)
    phi = rng.normal(size=(order, order))
    phi *= radius / np.max(np.abs(np.linalg.eigvals(phi)))
    gamma = rng.normal(size=order)
    x, plain = np.zeros(order), [np.zeros(order)]
    for _ in range(count - 1):
        x = np.dot(phi, x) + gamma
        plain.append(x)
    plain = np.array(plain)
    states = iterate_states(phi, gamma, count, BLOCK)
    scale = np.max(np.abs(plain))
    assert states.shape == plain.shape and np.max(np.abs(states - plain)) <= 1e-11 * scale
    assert iterate_states(phi, gamma, 0, BLOCK).shape == (0, order)
    assert iterate_states(phi, gamma, 1, BLOCK).tolist() == [[0.0] * order]


def test_a_slow_mode_cannot_hide_behind_the_run():
    """Issue 26: a ``passive: environment`` design at k_des 3000 N/m read 0.97 % over the
    0.3 s run; its static stiffness is 1912 N/m (57 % error, reached after about 30 s)."""
    data = np.load(Path(__file__).parent / "data" / "false_class_stable_loop.npz")
    loop = Lti(data["A"], data["B"], data["C"], data["D"], ("F_ext",),
               ("link_position", "link_velocity", "u"))  # fmt: skip
    spec = paper_spec(3000)
    desired = build_desired(spec)
    settings = spec.simulation
    metrics = measure_step(loop, desired, simulate_step(loop, settings),
                           simulate_step(desired, settings), 22.0, 0.02)  # fmt: skip
    static = 1.0 / loop.select(["link_position"]).dc_gain()[0, 0]  # oracle: the DC gain
    assert static == pytest.approx(1912, rel=1e-3)
    assert metrics.steady_state_error == pytest.approx(3000 / static - 1, rel=1e-9)
    assert metrics.max_tracking_error >= abs(metrics.steady_state_error)
    assert metrics.error_after_run >= abs(metrics.steady_state_error)
    assert metrics.slowest_time_constant > settings.duration


STIFF_ROTARY = {
    "name": "stiff-rotary",
    "actuator": {"kind": "rotary", "spring_stiffness": 77.5485, "link_inertia": 0.00579847,
                 "motor_inertia": 2.06137e-06, "gear_ratio": 61.0017,
                 "motor_damping": 2.24079e-05, "link_damping": 0.0560345, "max_torque": 130.051},
    "target": {"mass": 0.00938203, "damping": 7.63306, "stiffness": 0.0},
    "weights": {"sense": ["motor_position", "motor_velocity"]},
}  # fmt: skip
"""Found by random specs: a stable loop (poles from -1e-3 to -6.8e4 1/s, 60-digit checked)
with ||A||_1 5.8e8 and eigenvectors of condition 4.5e7, whose transition over one output
step scaling and squaring got with spectral radius 18.5: its step overflowed."""


def test_the_step_of_a_stable_but_ill_conditioned_loop_stays_bounded():
    d = design(spec_from_data(STIFF_ROTARY), analyze=False)
    loop = d.evaluation.loop
    assert loop.is_stable()
    h = d.spec.simulation.duration / (d.spec.simulation.samples - 1)
    phi, _ = _flow(loop.A, loop.B[:, 0], h, iterated=True)
    assert np.max(np.abs(np.linalg.eigvals(phi))) < 1.0
    assert np.all(np.isfinite(d.evaluation.response.outputs))
    assert d.evaluation.metrics.max_tracking_error < 1.0  # it tracks: a finite, sane step
