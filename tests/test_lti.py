"""The named state-space container: realization, interconnection by name, loop closing."""

import numpy as np
import pytest
from scipy import linalg

from sea_hinf.lti import Lti, bound_growth_rates, connect, lower_lft, static_gain, tf_to_lti
from sea_hinf.pipeline import design
from tests.conftest import PAPER_STIFFNESS, SPECS, in_unimodular_coordinates, paper_spec, spec_with

TRANSFER_FUNCTIONS = [
    ([1.0], [0.2, 49.0, 3000.0]),  # the paper's P_des at k_des 3000
    ([300000.0], [0.1, 1.0]),  # the paper's W_error
    ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]),  # biproper: feedthrough
    ([0.0, 0.0, 1.0], [1e-3, 0.3, 60.0, 3000.0]),  # leading zeros, third order
    ([0.0], [1.0, 2.0]),  # zero numerator
]


@pytest.mark.parametrize(("num", "den"), TRANSFER_FUNCTIONS)
def test_realization_has_the_transfer_functions_response(num, den):
    system = tf_to_lti(np.array(num), np.array(den), "g")
    omega = np.logspace(-2, 5, 40)
    expected = np.polyval(num, 1j * omega) / np.polyval(den, 1j * omega)
    got = system.freqresp(omega)[:, 0, 0]
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-15)
    assert system.order == len(np.trim_zeros(den, "f")) - 1
    assert all(name.startswith("g_x") for name in system.states)


def test_static_gain_has_no_states():
    system = tf_to_lti(np.array([6.0]), np.array([2.0]))
    assert system.order == 0
    assert system.D[0, 0] == 3.0


def test_improper_transfer_function_is_rejected():
    with pytest.raises(ValueError, match="improper"):
        tf_to_lti(np.array([1.0, 0.0, 0.0]), np.array([1.0, 1.0]))


@pytest.mark.parametrize("seed", range(3))
def test_freqresp_matches_python_control(seed):
    control = pytest.importorskip("control")
    rng = np.random.default_rng(seed)
    n, m, p = 6, 2, 3
    A = rng.normal(size=(n, n)) * 100 - 300 * np.eye(n)
    system = Lti(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m)))
    omega = np.logspace(-1, 5, 50)
    expected = control.ss(system.A, system.B, system.C, system.D).frequency_response(omega)
    got = system.freqresp(omega)  # (len(omega), p, m); control's is (p, m, len(omega))
    np.testing.assert_allclose(got, np.moveaxis(expected.complex, -1, 0), rtol=1e-10, atol=1e-14)


def test_freqresp_of_the_paper_loop_matches_python_control():
    """The weighted closed loop (order 14, poles from 1 to 3e4 rad/s) on its plot grid."""
    control = pytest.importorskip("control")
    from sea_hinf.analysis.frequency import frequency_grid
    from tests.conftest import paper_design

    system = paper_design(3000).synthesis.closed_loop
    omega = frequency_grid(system)
    expected = control.ss(system.A, system.B, system.C, system.D).frequency_response(omega)
    got, expected = system.freqresp(omega), np.moveaxis(expected.complex, -1, 0)
    scale = np.max(np.abs(expected))  # tiny entries next to large ones agree to that scale
    np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-10 * scale)
    np.testing.assert_array_equal(system.freqresp(omega[:3]), got[:3])  # the kept form


def test_freqresp_of_a_badly_scaled_admittance_matches_30_digits():
    """A 56-state passive design's admittance (A's entries from 1 to 5e9) at its near-zeros
    of Re Y: unbalanced, the response was off by 4e-7 |Y| and Re Y had the wrong sign at 582
    and 975 rad/s (-3.1e-7 |Y| for +6.1e-8); the value at 1820 rad/s is truly negative.
    (30 digits: the matrices' own 16 digits and a condition number below 1e10 need no more.)"""
    import mpmath

    from tests.test_passivity import load_admittance

    system = load_admittance("badly_scaled_admittance.npz")
    omega = np.array([582.0, 1820.0])
    mpmath.mp.dps = 30
    A, B, C = (mpmath.matrix(x.tolist()) for x in (system.A, system.B, system.C))
    eye = mpmath.eye(system.order)
    exact = np.array(
        [complex((C * mpmath.lu_solve(1j * w * eye - A, B))[0]) + system.D[0, 0] for w in omega]
    )
    got = system.freqresp(omega)[:, 0, 0]
    np.testing.assert_allclose(got, exact, rtol=1e-9)
    np.testing.assert_array_equal(np.sign(got.real), np.sign(exact.real))


@pytest.mark.parametrize("system", ["paper weighted loop", "badly scaled admittance"])
def test_scan_response_agrees_with_freqresp(system):
    """The Schur route of dense scans, against the balanced direct solve (1e-10 or better)."""
    from tests.conftest import paper_design
    from tests.test_passivity import load_admittance

    if system == "paper weighted loop":
        lti = paper_design(3000).synthesis.closed_loop.select(["z_error"], ["w_ext"])
    else:
        lti = load_admittance("badly_scaled_admittance.npz")
    omega = np.geomspace(1e-1, 1e6, 301)
    exact, got = lti.freqresp(omega), lti.scan_response(omega)
    peak = np.abs(exact).max()
    assert np.abs(got - exact).max() <= 1e-7 * peak  # 1.5e-8 measured
    shown = np.abs(exact) > 1e-6 * peak  # relative, where the response is not negligible
    np.testing.assert_allclose(got[shown], exact[shown], rtol=1e-7)  # 2e-8 measured


def test_freqresp_of_a_static_gain_is_its_gain():
    system = Lti(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.array([[2.0, -1.0]]))
    np.testing.assert_array_equal(system.freqresp(np.array([0.0, 1.0]))[:, 0], [[2, -1], [2, -1]])


def _block(num, den, u, y):
    sys = tf_to_lti(np.array(num, float), np.array(den, float))
    return Lti(sys.A, sys.B, sys.C, sys.D, (u,), (y,))


def test_connect_wires_blocks_by_name():
    """Series and a summing junction: y = G2 (G1 r - r), checked against the products."""
    g1, g2 = _block([1.0], [1.0, 2.0], "r", "a"), _block([3.0, 1.0], [1.0, 5.0], "e", "y")
    junction = static_gain([[1.0, -1.0]], ("a", "r"), ("e",))
    system = connect([g1, junction, g2], ("r",), ("y", "a"))
    s = 2j
    expected = (3 * s + 1) / (s + 5) * (1 / (s + 2) - 1)
    response = system.freqresp(np.array([2.0]))[0]
    assert response[0, 0] == pytest.approx(expected)
    assert response[1, 0] == pytest.approx(1 / (s + 2))


@pytest.mark.parametrize(
    ("blocks", "outputs", "message"),
    [
        ([static_gain([[1.0]], ("r",), ("a",)), static_gain([[2.0]], ("r",), ("a",))], ("a",),
         "more than one source: a"),
        ([static_gain([[1.0]], ("b",), ("a",))], ("a",), "without a source: b"),
        ([static_gain([[1.0]], ("b",), ("a",)), static_gain([[1.0]], ("a",), ("b",))], ("a",),
         "algebraic loop"),
    ],
)  # fmt: skip
def test_connect_refuses_bad_wiring(blocks, outputs, message):
    with pytest.raises(ValueError, match=message):
        connect(blocks, ("r",), outputs)


def test_lower_lft_closes_by_signal_name():
    """u = k y around x' = -x + u, y = x: the pole moves to -1 + k, whatever the order."""
    plant = Lti(np.array([[-1.0]]), np.array([[1.0, 1.0]]), np.array([[1.0], [1.0]]),
                np.zeros((2, 2)), ("u", "w"), ("y", "z"))  # fmt: skip
    controller = static_gain([[0.5]], ("y",), ("u",))
    loop = lower_lft(plant, controller)
    assert loop.inputs == ("w",) and loop.outputs == ("z",)
    assert loop.poles()[0].real == pytest.approx(-0.5)


@pytest.mark.parametrize("reordered", [False, True])
def test_lower_lft_matches_the_transfer_function_formula(reordered):
    """The closed loop's response is ``P11 + P12 K (I - P22 K)^-1 P21`` at every frequency,
    whether the plant lists u and y last (closed in place) or elsewhere (reordered first)."""
    rng = np.random.default_rng(5)
    n, nk = 4, 3
    A = rng.normal(size=(n, n)) - 3 * np.eye(n)
    B, C, D = rng.normal(size=(n, 3)), rng.normal(size=(3, n)), rng.normal(size=(3, 3))
    D[1:, 1:] = 0.0  # no feedthrough from u = inputs 1, 2 to y = outputs 1, 2
    inputs, outputs = ("w", "u1", "u2"), ("z", "y1", "y2")
    order = [1, 0, 2] if reordered else [0, 1, 2]
    plant = Lti(A, B[:, order], C[order], D[np.ix_(order, order)],
                tuple(inputs[i] for i in order), tuple(outputs[i] for i in order))  # fmt: skip
    Ak, Bk = rng.normal(size=(nk, nk)) - 2 * np.eye(nk), rng.normal(size=(nk, 2))
    K = Lti(Ak, Bk, rng.normal(size=(2, nk)), rng.normal(size=(2, 2)), ("y1", "y2"), ("u1", "u2"))
    loop = lower_lft(plant, K)
    assert loop.inputs == ("w",) and loop.outputs == ("z",)
    omega = np.array([0.1, 1.0, 10.0])
    P = Lti(A, B, C, D).freqresp(omega)
    Kw = K.freqresp(omega)
    for k in range(len(omega)):
        P11, P12, P21, P22 = P[k, :1, :1], P[k, :1, 1:], P[k, 1:, :1], P[k, 1:, 1:]
        expected = P11 + P12 @ Kw[k] @ np.linalg.solve(np.eye(2) - P22 @ Kw[k], P21)
        np.testing.assert_allclose(loop.freqresp(omega[k : k + 1])[0], expected, rtol=1e-10)


def test_poles_are_kept_read_only():
    """The poles are computed once per system: a caller cannot change them for the others."""
    system = Lti(np.diag([-2.0, -1.0]), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    poles = system.poles()
    np.testing.assert_array_equal(poles, [-2.0, -1.0])
    with pytest.raises(ValueError, match="read-only"):
        poles[0] = 1.0


def test_block_diagonal_is_scipys():
    """Blocks with no rows or no columns (static gains' A, B, C) included."""
    from sea_hinf.lti import _block_diagonal

    rng = np.random.default_rng(2)
    shapes = [(2, 3), (0, 0), (0, 2), (3, 0), (1, 1), (4, 2)]
    blocks = [rng.normal(size=shape) for shape in shapes]
    for start in range(len(blocks)):
        chosen = blocks[start:] + blocks[:start]
        np.testing.assert_array_equal(_block_diagonal(chosen), linalg.block_diag(*chosen))


def test_rescaled_is_the_diagonal_similarity():
    """Exactly ``similar(diag(s))`` for powers of two; the same response for any scales."""
    rng = np.random.default_rng(4)
    system = Lti(rng.normal(size=(5, 5)) * 1e3, rng.normal(size=(5, 2)), rng.normal(size=(3, 5)),
                 rng.normal(size=(3, 2)))  # fmt: skip
    powers = 2.0 ** rng.integers(-20, 20, 5)
    exact, reference = system.rescaled(powers), system.similar(np.diag(powers))
    for name in "ABCD":
        np.testing.assert_array_equal(getattr(exact, name), getattr(reference, name))
    omega = np.array([0.3, 3.0, 30.0])
    any_scales = system.rescaled(10 ** rng.uniform(-3, 3, 5))
    np.testing.assert_allclose(any_scales.freqresp(omega), system.freqresp(omega), rtol=1e-9)


def exact_axis_spectrum(rng: np.random.Generator, shift: float) -> tuple[np.ndarray, float]:
    """Return a random real matrix whose eigenvalues are known exactly, and its largest real
    part.

    Rotations ``[[s, w], [-w, s]]`` (``s +- j w``, integer ``w``; on the imaginary axis for
    ``s = 0``), sometimes a Jordan block at ``s`` (a free mass's double pole for ``s = 0``)
    and dyadic stable values, coupled by small integers above the diagonal blocks, in
    coordinates of a random unimodular integer matrix. ``shift`` ``s`` is dyadic and every
    product exact, so the floating-point matrix has exactly this spectrum: an oracle that
    owes nothing to an eigenvalue solver.
    """
    blocks = [shift * np.eye(2) + w * np.array([[0.0, 1.0], [-1.0, 0.0]])
              for w in rng.integers(1, 9, int(rng.integers(1, 3)))]  # fmt: skip
    if rng.random() < 0.3:
        blocks.append(np.array([[shift, 1.0], [0.0, shift]]))
    stable = rng.choice([-0.25, -0.5, -1.0, -3.0], int(rng.integers(1, 4)))
    sizes = [2] * len(blocks) + [1] * len(stable)
    owner = np.repeat(np.arange(len(sizes)), sizes)  # the diagonal block of each row
    A = linalg.block_diag(*blocks, np.diag(stable))
    above = owner[:, None] < owner[None, :]  # block upper triangular: the spectrum stays
    A[above] = rng.integers(-2, 3, int(np.sum(above)))
    return in_unimodular_coordinates(rng, A, 8, 1), max(shift, float(np.max(stable)))


def test_a_pole_on_the_axis_is_never_stable_on_seeded_exact_spectra():
    """Every continuous verdict reads :func:`bound_growth_rates`. On 200 matrices with poles
    exactly on the imaginary axis (the oracle: :func:`exact_axis_spectrum`), none is stable;
    the largest real part computed plainly was negative on 39 of them, each a verdict
    resting on rounding. The same matrices with the axis poles moved to -2^-6 are stable,
    their growth rate within 1e-6 of the exact one (a Jordan block moves by sqrt(eps))."""
    fooled = 0
    for seed in range(200):
        on_axis, _ = exact_axis_spectrum(np.random.default_rng(seed), 0.0)
        fooled += int(np.max(np.linalg.eigvals(on_axis).real) < 0.0)
        n = len(on_axis)
        system = Lti(on_axis, np.zeros((n, 0)), np.zeros((0, n)), np.zeros((0, 0)))
        assert bound_growth_rates(on_axis) >= 0.0 and not system.is_stable()
        inside, rate = exact_axis_spectrum(np.random.default_rng(seed), -(2.0**-6))
        assert abs(float(bound_growth_rates(inside)) - rate) < 1e-6
    assert fooled > 20  # the family does reach the case the resolution is for


def ill_conditioned_axis_pair(
    rng: np.random.Generator, shift: float, coupling: float = 2.0**8
) -> np.ndarray:
    """A rotation ``s +- j w`` coupled by ``coupling`` to a twin at ``-2^-10 +- j w``: with
    2^8, its eigenvalues' condition is up to 6e17 (median 8e5), so computed they leave the
    axis by up to 1.6e-6, beyond the resolution (at most 1.1e-8). Dyadic stable values
    below, unimodular coordinates: the spectrum is exact."""
    rotation = float(rng.integers(1, 9)) * np.array([[0.0, 1.0], [-1.0, 0.0]])
    stable = rng.choice([-0.25, -0.5, -1.0, -3.0], int(rng.integers(1, 3)))
    A = linalg.block_diag(shift * np.eye(2) + rotation, rotation - 2.0**-10 * np.eye(2),
                          np.diag(stable))  # fmt: skip
    A[:2, 2:4] = (rng.integers(-2, 3, (2, 2)) + np.eye(2)) * coupling
    A[:4, 4:] = rng.integers(-2, 3, (4, len(stable)))
    A[4:, 4:] += np.triu(rng.integers(-2, 3, (len(stable), len(stable))), 1)
    return in_unimodular_coordinates(rng, A, 8, 1)


def test_an_ill_conditioned_pole_on_the_axis_is_never_stable():
    """The resolution covers axis poles of condition up to 1e3. Worse conditioned ones,
    computed beyond it, fooled the rule on 61 of these 200 matrices (poles exactly on the
    axis); the exact Hurwitz test now decides them. The same matrices with the axis pair at
    -2^-20 stay stable at their computed rate, 86 of them confirmed by the exact test."""
    beyond = 0
    for seed in range(200):
        on_axis = ill_conditioned_axis_pair(np.random.default_rng(seed), 0.0)
        resolution = 1e3 * len(on_axis) * np.finfo(float).eps * np.linalg.norm(
            linalg.matrix_balance(on_axis, permute=True, separate=False)[0], 1)  # fmt: skip
        beyond += int(np.max(np.linalg.eigvals(on_axis).real) < -resolution)
        assert bound_growth_rates(on_axis) >= 0.0
        inside = ill_conditioned_axis_pair(np.random.default_rng(seed), -(2.0**-20))
        computed = np.max(np.linalg.eigvals(inside).real)
        assert float(bound_growth_rates(inside)) == computed < 0.0
    assert beyond > 20  # the family reaches past the resolution


@pytest.mark.parametrize("coupling", [2.0**14, 2.0**16])
def test_a_pole_on_the_axis_computed_far_from_it_is_never_stable(coupling):
    """Coupled harder, the axis pair is computed more than 1e-5 of the spectral radius off
    the axis (20 to 30 of these 200 on six BLAS kernels), where a gate had taken every real
    part as certain and called them stable. Every loop computed stable is now bounded, and
    none of these is."""
    far = 0
    for seed in range(200):
        on_axis = ill_conditioned_axis_pair(np.random.default_rng(seed), 0.0, coupling)
        values = np.linalg.eigvals(on_axis)
        far += int(np.max(values.real) < -1e-5 * np.max(np.abs(values)))
        assert bound_growth_rates(on_axis) >= 0.0
    assert far > 10  # the family reaches past the gate (20 to 30 on six BLAS kernels)


def test_a_slow_well_conditioned_mode_of_a_stiff_loop_is_certain():
    """A pole at -3e-6 1/s beside one at -1e7 1/s (in random orthogonal coordinates) lies
    within the resolution (8.9e-6), but its first-order bound is 9e-9: stable, as the slow coupled
    modes of a passive design against a soft wall are. The resolution alone had called them
    in doubt, and the passive designs with the baseline's sensors then failed."""
    Q = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))[0]
    A = Q @ np.diag([-3e-6, -1e7, -2e6]) @ Q.T
    assert bound_growth_rates(A) == pytest.approx(-3e-6, rel=1e-2)
    resolution = 1e3 * 3 * np.finfo(float).eps * np.linalg.norm(A, 1)
    assert resolution > 3e-6  # the case the first-order bound is for


def test_growth_rates_of_a_stack_are_each_matrix_s():
    """A stack gives one growth rate per matrix, the same as one at a time (the coupled
    class test's batches), and a system without states has ``-inf``."""
    rotation = linalg.block_diag([[0.0, 1.0], [-1.0, 0.0]], -1.0)  # +-j on the axis
    stack = np.concatenate([np.random.default_rng(4).normal(size=(3, 3, 3)),
                            [rotation, -np.eye(3)]])  # fmt: skip
    rates = bound_growth_rates(stack.reshape(5, 1, 3, 3))
    assert rates.shape == (5, 1) and rates[3, 0] >= 0.0 and rates[4, 0] == -1.0
    np.testing.assert_array_equal(rates[:, 0], [bound_growth_rates(m) for m in stack])
    assert bound_growth_rates(np.zeros((0, 0))) == -np.inf
    assert Lti(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))).is_stable()


def test_an_undamped_sea_closed_by_a_spring_is_not_stable():
    """The paper's SEA with no damping, its motor position fed back by a spring: a
    conservative loop, its poles on the axis. A largest real part below 0 had called 11 of
    40 such loops (spring 10 to 1e5 N/m) stable; none is."""
    from sea_hinf.loop import close_physical_loop

    spec = spec_with(3000, actuator={"motor_damping": 0.0})
    for spring in np.geomspace(10.0, 1e5, 40):
        K = Lti(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.array([[-spring, 0.0]]),
                ("y_motor_position", "y_link_position"), ("u",))  # fmt: skip
        loop = close_physical_loop(spec, K)
        assert np.max(np.abs(loop.poles().real)) < 1e-10 * np.max(np.abs(loop.poles()))
        assert not loop.is_stable() and loop.growth_rate() >= 0.0


def assert_far_from_the_axis(monkeypatch, designs) -> None:
    """Run ``designs``; over every loop asked whether it is stable and found so, assert that
    the largest real part is at least 100 resolutions from the axis."""
    from sea_hinf import lti

    asked = []
    is_stable = lti.Lti.is_stable

    def spy(system):
        stable = is_stable(system)
        if stable and system.order:
            asked.append(system.A)
        return stable

    monkeypatch.setattr(lti.Lti, "is_stable", spy)
    designs()
    eps = np.finfo(float).eps
    assert len(asked) > 100
    for A in asked:
        norm = np.linalg.norm(linalg.matrix_balance(A, permute=True, separate=False)[0], 1)
        values, n = np.linalg.eigvals(A), len(A)
        assert -np.max(values.real) > 100.0 * lti.AXIS_RESOLUTION * n * eps * norm


def test_the_resolution_is_far_from_every_paper_design(monkeypatch):
    """The resolution must not put a sound design in doubt. On every loop the synthesis of
    the paper's three cases finds stable, the nearest is 6.0e5 resolutions from the axis
    (every shipped spec: ``make oracle``)."""
    assert_far_from_the_axis(monkeypatch, lambda: [design(paper_spec(k)) for k in PAPER_STIFFNESS])


@pytest.mark.oracle
def test_the_resolution_is_far_from_every_shipped_design(monkeypatch):
    """As above, over every shipped spec's design (measured: nearest 568 resolutions, a
    passive design's 12-state loop with a pole at -1.0e-3 1/s)."""
    from sea_hinf.errors import DesignError
    from sea_hinf.loading import load_spec

    def every_spec():
        for path in sorted(SPECS.glob("*.yaml")):
            try:
                design(load_spec(path))
            except DesignError:  # a spec that fails its design (exit 1) asked what it asked
                continue

    assert_far_from_the_axis(monkeypatch, every_spec)
