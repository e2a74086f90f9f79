import math

import numpy as np

from wmr_gym import libm
from wmr_gym.fractional import TAIL_HEAD, memory_horizon, mode_constants, tail_factors, tail_table


def test_the_libm_functions_are_maths_element_by_element_in_the_input_shape():
    x = np.random.default_rng(0).uniform(-3.0, 3.0, (40, 25))
    for ours, ref in [(libm.atan, math.atan), (libm.exp, math.exp)]:
        y = ours(x)
        assert y.shape == x.shape and y.dtype == np.float64
        np.testing.assert_array_equal(y.ravel(), [ref(v) for v in x.ravel().tolist()])
    assert libm.exp(0.5).shape == () and libm.exp(0.5) == math.exp(0.5)
    assert libm.atan([]).shape == (0,)


def test_the_numpy_paths_tail_factors_are_the_compiled_tables_bit_for_bit():
    """The compiled loop reads Caputo's tail factors from tail_table (a numba kernel); the numpy loop
    computes them per sample with tail_factors. numpy's own exp differs from libm's on AVX-512 machines."""
    h, horizon = 0.01, 20.0
    table = tail_table(h, horizon, 500)
    rho = mode_constants(h, memory_horizon(h, horizon))[0]
    for k in range(500):
        np.testing.assert_array_equal(tail_factors(rho, k * h), table[k, TAIL_HEAD:])
