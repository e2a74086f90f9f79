import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from libm_numpy import own_simd_targets, run_with_libm
from scipy.special import gamma

from wmr_gym.fractional import (
    TAIL_HEAD,
    FractionalMemory,
    channel_state_size,
    fractional_step2,
    mode_constants,
    n_modes,
    pack_channel,
    soe_nodes,
    soe_weights,
    tail_table,
)

ORDERS = np.array([0.0, 0.02, 0.1, 0.5, 0.9, 1.0])


def run(signal, orders_int, orders_der, h, horizon):
    t = np.arange(0.0, horizon + h / 2, h)
    mem = FractionalMemory(orders_int, orders_der, 1, h, horizon)
    out = [mem(np.full((orders_int.size, 1), signal(tk))) for tk in t]
    integral = np.array([o[0][:, 0] for o in out])
    derivative = np.array([o[1][:, 0] for o in out])
    return t, integral, derivative


@pytest.mark.parametrize("h", [0.001, 0.02])
def test_operators_match_the_closed_forms_for_a_ramp(h):
    t, integral, derivative = run(lambda s: s, ORDERS, ORDERS, h, 20.0)
    window = t >= 0.1
    for j, a in enumerate(ORDERS):
        exact_int = t ** (1 + a) / gamma(2 + a)
        exact_der = t ** (1 - a) / gamma(2 - a)
        np.testing.assert_allclose(integral[window, j], exact_int[window], rtol=1e-2, err_msg=f"D^-{a} t")
        np.testing.assert_allclose(derivative[window, j], exact_der[window], rtol=1e-2, err_msg=f"D^{a} t")


def test_operators_are_accurate_well_beyond_one_percent_for_a_ramp():
    # the ramp is exact for the product integration; only the SOE kernel error is left
    t, integral, derivative = run(lambda s: s, ORDERS, ORDERS, 0.02, 20.0)
    window = t >= 0.1
    for j, a in enumerate(ORDERS):
        assert np.max(np.abs(integral[window, j] / (t[window] ** (1 + a) / gamma(2 + a)) - 1)) < 1e-3
        assert np.max(np.abs(derivative[window, j] / (t[window] ** (1 - a) / gamma(2 - a)) - 1)) < 1e-3


def test_operators_converge_for_a_smooth_nonlinear_signal():
    # D^-a t^2 = 2 t^(2+a) / Gamma(3+a), D^a t^2 = 2 t^(2-a) / Gamma(3-a)
    t, integral, derivative = run(lambda s: s * s, ORDERS, ORDERS, 0.001, 20.0)
    window = t >= 0.1
    for j, a in enumerate(ORDERS):
        np.testing.assert_allclose(integral[window, j], 2 * t[window] ** (2 + a) / gamma(3 + a), rtol=1e-2)
        np.testing.assert_allclose(derivative[window, j], 2 * t[window] ** (2 - a) / gamma(3 - a), rtol=1e-2)


def test_the_integral_keeps_its_whole_memory():
    # a unit pulse over the first second, then zero: the order-1 integral must stay at 1
    h = 0.02
    mem = FractionalMemory(np.array([1.0]), np.array([0.5]), 1, h, 30.0)
    values = [mem(np.array([[1.0 if k * h < 1.0 else 0.0]]))[0][0, 0] for k in range(1500)]
    area = h * (50 - 0.5)  # trapezoid area of the sampled pulse (49 full intervals + the ramp down)
    assert values[-1] == pytest.approx(area, rel=2e-3)


def test_order_zero_integral_is_the_identity_and_order_one_derivative_a_difference():
    h = 0.01
    mem = FractionalMemory(np.array([0.0]), np.array([1.0]), 1, h, 5.0)
    rng = np.random.default_rng(0)
    samples = rng.normal(size=200)
    prev = None
    for s in samples:
        integral, derivative = mem(np.array([[s]]))
        assert integral[0, 0] == pytest.approx(s, abs=1e-12)
        if prev is not None:
            assert derivative[0, 0] == pytest.approx((s - prev) / h, rel=1e-9, abs=1e-9)
        prev = s


def test_runs_and_channels_are_independent():
    h, n = 0.02, 4
    rng = np.random.default_rng(1)
    lam, mu = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    signals = rng.normal(size=(100, n, 2)).cumsum(axis=0)
    batch = FractionalMemory(lam, mu, 2, h, 5.0)
    out = np.array([np.stack(batch(s)) for s in signals])  # (T, 2, n, 2)
    for i in range(n):
        for c in range(2):
            single = FractionalMemory(lam[i : i + 1], mu[i : i + 1], 1, h, 5.0)
            ref = np.array([np.stack(single(s[i : i + 1, c : c + 1])) for s in signals])
            np.testing.assert_allclose(out[:, :, i, c], ref[:, :, 0, 0], rtol=1e-12, atol=1e-12)


def test_soe_kernel_is_accurate_on_its_range():
    h, horizon = 0.02, 30.0
    rho = soe_nodes(h, horizon)
    tau = np.geomspace(h, horizon, 500)
    for a in [0.02, 0.1, 0.5, 0.9, 0.98]:
        w = soe_weights(np.array([a]), rho)[0]
        approx = (w * np.exp(-np.outer(tau, rho))).sum(axis=1)
        np.testing.assert_allclose(approx, tau ** (a - 1) / gamma(a), rtol=1e-3)


def _numpy_weights(order, rho):
    """The weights written with numpy's ufuncs (the formula of soe_weights' docstring, np.sinc's guard)."""
    a = np.asarray(order, dtype=float)[:, None]
    x = np.pi * (1.0 - a)
    x = np.where(x, x, np.finfo(float).eps)
    tail = np.sin(x) / x * (rho[0] * 3.0) ** (1.0 - a)
    return np.concatenate([tail, np.sin(np.pi * a) / np.pi * rho[None, 1:] ** (1.0 - a)], axis=1)


def _packed_numpy(lam, mu, h, horizon):
    """pack_channel's block from numpy ufuncs and the module's documented layout, as an oracle."""
    rho, decay, m0, m1 = mode_constants(h, max(horizon, 128.0, h))
    w_int, w_der = _numpy_weights(lam, rho), _numpy_weights(1.0 - mu, rho)
    n, j = lam.size, rho.size
    out = np.zeros((n, 7 + 7 * j))
    out[:, 0], out[:, 5], out[:, 6], out[:, 4] = lam, h, j, lam == 0.0
    out[:, 1] = h**lam / gamma(lam + 2.0)
    out[:, 2] = h ** (-mu) / gamma(2.0 - mu)
    out[:, 3] = (w_der * decay).sum(axis=1)
    modes = out[:, 7:].reshape(n, j, 7)
    modes[:, :, 0], modes[:, :, 1], modes[:, :, 2] = w_int * decay, -(w_der * decay * rho), w_der
    modes[:, :, 3], modes[:, :, 4], modes[:, :, 5], modes[:, :, 6] = rho, decay, m1, m0 - m1
    return out


#: numpy's own SIMD sin and pow (on an AVX-512 CPU) are each within a couple of ulp of libm's; the formula composes
#: the two with a division and a product, so the compiled block (libm) may differ from it by a few ulp there.
OWN_SIMD_ULP = 4


@pytest.mark.parametrize(("h", "horizon"), [(0.01, 30.0), (0.001, 30.0), (0.05, 300.0)])
def test_the_compiled_block_is_numpys_formula(h, horizon):
    """The compiled weights and block (libm's sin and pow) against numpy's ufuncs: the same bits where numpy calls
    libm for them, within :data:`OWN_SIMD_ULP` where numpy runs its own AVX-512 functions (the bits are then checked
    in a child process with those off: the next test)."""
    maxulp = OWN_SIMD_ULP if own_simd_targets() else 0
    rng = np.random.default_rng(3)
    lam = np.r_[0.0, 1.0, 5e-324, 1.0 - 2.0**-53, rng.uniform(0, 1, 60)]
    mu = np.r_[1.0, 0.0, 1.0 - 2.0**-53, 5e-324, rng.uniform(0, 1, 60)]
    rho = mode_constants(h, max(horizon, 128.0))[0]
    np.testing.assert_array_max_ulp(soe_weights(lam, rho), _numpy_weights(lam, rho), maxulp=maxulp)
    np.testing.assert_array_max_ulp(
        pack_channel(lam, mu, h, horizon), _packed_numpy(lam, mu, h, horizon), maxulp=maxulp
    )


@pytest.mark.skipif(not own_simd_targets(), reason="numpy's sin and pow are libm's here: the test above held the bits")
def test_the_compiled_block_is_numpys_formula_to_the_bit_where_numpy_is_libm():
    run = run_with_libm([f"tests/{Path(__file__).name}::test_the_compiled_block_is_numpys_formula"])
    assert run.returncode == 0 and " passed" in run.stdout, run.stdout[-3000:] + run.stderr[-2000:]


_PACK_DIGEST = """
import hashlib, sys
import numpy as np
import wmr_gym.jit
from wmr_gym.fractional import pack_channel
if sys.argv[1] == "python":
    wmr_gym.jit.disable_compiled("the test asks for the Python functions")
lam = np.linspace(0.0, 1.0, 41)
print(hashlib.sha1(pack_channel(lam, lam[::-1].copy(), 0.01, 30.0).tobytes()).hexdigest())
"""


def test_the_block_is_the_same_bits_without_the_compiler():
    """With the compiled backend off (a compile failure, or no numba), the Python functions fill the same block."""
    digests = {
        mode: subprocess.run(
            [sys.executable, "-W", "ignore", "-c", _PACK_DIGEST, mode], capture_output=True, text=True, check=True
        ).stdout.strip()
        for mode in ("compiled", "python")
    }
    lam = np.linspace(0.0, 1.0, 41)
    here = hashlib.sha1(pack_channel(lam, lam[::-1].copy(), 0.01, 30.0).tobytes())
    assert digests["python"] == digests["compiled"] == here.hexdigest()


@pytest.mark.parametrize(
    ("lam", "mu", "message"),
    [([1.2], [0.3], r"lambda orders must lie in \[0, 1\]"), ([0.2], [np.nan], r"mu orders must lie in \[0, 1\]"),
     ([[0.2]], [0.3], r"lambda must have shape \(n,\)"), ([0.2, 0.1], [0.3], "lambda and mu shapes differ")],
)  # fmt: skip
def test_pack_channel_names_bad_orders(lam, mu, message):
    with pytest.raises(ValueError, match=message):
        pack_channel(np.array(lam), np.array(mu), 0.01, 30.0)


@pytest.mark.parametrize("bad", [-0.1, 1.1, np.nan])
def test_orders_outside_zero_one_are_rejected(bad):
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        FractionalMemory(np.array([bad]), np.array([0.5]), 1, 0.01, 1.0)


def test_tail_rows_hold_the_caputo_factors_of_their_sample():
    """Row k of a tail table is [t_k, rho_0, J, exp(-rho_j t_k)]: the factors of Caputo's e(0) correction."""
    h, horizon, n = 0.01, 30.0, 400
    table = tail_table(h, horizon, n)
    rho = mode_constants(h, 128.0)[0]  # the memory is built for at least 128 s
    assert table.shape == (n, TAIL_HEAD + rho.size) and not table.flags.writeable
    t = np.arange(n) * h
    np.testing.assert_array_equal(table[:, 0], t)
    assert np.all(table[:, 1] == rho[0]) and np.all(table[:, 2] == rho.size)
    np.testing.assert_array_max_ulp(table[:, TAIL_HEAD:], np.exp(-rho[None, :] * t[:, None]), maxulp=1)
    assert tail_table(h, horizon, n) is table  # one table for every batch of that memory


def _two_channel_steps(h, horizon, rows, ao, n_steps=60):
    """(D^-lambda, D^mu) of both channels over n_steps samples of e(t) = 1 + t (e(0) != 0), the k-th sample
    given ``rows[k]`` as its aux row (None: an empty row)."""
    block = pack_channel(np.array([0.4]), np.array([0.6]), h, horizon)[0]
    state = np.zeros(2 * channel_state_size(n_modes(h, horizon)))
    out = []
    for k in range(n_steps):
        aux = np.zeros(1) if rows is None else np.ascontiguousarray(rows[k])
        e = 1.0 + k * h
        out.append(fractional_step2(block, 0, state, 0, e, -2.0 * e, aux, ao))
    return np.array(out)


def test_the_step_reads_the_caputo_factors_only_from_a_tail_row_that_fits():
    """With e(0) != 0 the step reads the J factors from its sample's tail row (the same bits as computing
    them); a row of another sample or of another memory is not read (computed instead)."""
    h, horizon = 0.01, 30.0
    computed = _two_channel_steps(h, horizon, None, -1)
    table = tail_table(h, horizon, 61)
    np.testing.assert_array_equal(_two_channel_steps(h, horizon, table, 0), computed)
    poisoned = table.copy()
    poisoned[:, TAIL_HEAD:] *= 2.0
    read = _two_channel_steps(h, horizon, poisoned, 0)
    assert np.all(read[1:, 1] != computed[1:, 1]) and np.all(read[1:, 3] != computed[1:, 3])  # the rows were read
    np.testing.assert_array_equal(read[:, [0, 2]], computed[:, [0, 2]])  # the integrals take no tail
    for other in (table[1:], tail_table(h, 1000.0, 61), tail_table(2 * h, horizon, 61)):  # sample, horizon, period
        np.testing.assert_array_equal(_two_channel_steps(h, horizon, other, 0), computed)
    shifted = np.zeros((61, 2 + table.shape[1]))
    shifted[:, 2:] = table
    np.testing.assert_array_equal(_two_channel_steps(h, horizon, shifted, 2), computed)  # read at its offset


def test_a_memorys_output_does_not_depend_on_the_batch_it_is_in():
    """numpy adds a single column pairwise and two or more in order: a run alone must read as in a batch."""
    from wmr_gym.fractional import FractionalMemory

    rng = np.random.default_rng(1)
    lam, mu = rng.random(11), rng.random(11)
    batch, alone = FractionalMemory(lam, mu, 1, 0.02, 10.0), FractionalMemory(lam[3:4], mu[3:4], 1, 0.02, 10.0)
    for e in rng.normal(size=(40, 11, 1)):
        (bi, bd), (ai, ad) = batch(e), alone(e[3:4])
        assert bi[3, 0] == ai[0, 0] and bd[3, 0] == ad[0, 0]
