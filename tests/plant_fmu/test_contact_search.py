"""The contact search visits only the pegs near a link, and its sums are a full scan's, bit for bit.

Both flavours find the link-peg pairs that can touch from a box of half side l + reach around
each link's centre: numpy by a sorted sweep in x (GroundContact.near_pairs), kernel.c by a
uniform grid of cells. Both take the pairs by ascending link, then peg, the order of a scan
over every pair, so the force and torque sums are the scan's to the last bit (not to a
tolerance): the references here are scans over every pair, written out in the test.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plant_fmu.snake_plant import kernel
from plant_fmu.snake_plant.fmu_loader import double_pointer
from plant_fmu.snake_plant.ground import GroundContact, GroundSettings
from plant_fmu.snake_plant.model import SnakeModel, SnakeParameters
from tests.helpers import compiled_kernel


def scan_contacts(ground, e, z_dot, theta_dot, z):
    """GroundContact.contacts' law over every link-peg pair, in the scan's order (i, then j)."""
    f, tau = np.zeros(len(e), dtype=complex), np.zeros(len(e))
    size, moment, count = np.zeros(len(e)), np.zeros(len(e)), 0
    centres, l = ground.pegs[:, 0] + 1j * ground.pegs[:, 1], ground.l
    rel = centres[None, :] - z[:, None]
    s = np.clip((rel * e.conj()[:, None]).real, -l[:, None], l[:, None])
    gap = z[:, None] + s * e[:, None] - centres[None, :]
    dist = np.abs(gap)
    i, j = np.nonzero(dist < ground.reach[None, :])
    nu = gap[i, j] / np.maximum(dist[i, j], 1e-12)
    q_dot = z_dot[i] + s[i, j] * theta_dot[i] * (1j * e[i])
    normal = np.maximum(0.0, ground.k * (ground.reach[j] - dist[i, j])
                        * (1.0 - ground.d * (q_dot * nu.conj()).real))
    slip = (q_dot * (1j * nu).conj()).real
    force = normal * nu - ground.mu_c * normal * np.tanh(slip / ground.v_eps) * (1j * nu)
    np.add.at(f, i, force)
    np.add.at(tau, i, s[i, j] * (e[i].conj() * force).imag)
    np.add.at(size, i, np.abs(force))
    np.add.at(moment, i, s[i, j] * np.abs(force))
    count = int(i.size)
    return f, tau, count, np.divide(moment, size, out=np.zeros(len(e)), where=size > 0.0)


def field_case(rng, n, pegs, spread):
    """(parameters, ground settings) of n links and ``pegs`` pegs over a square of side
    ``spread``, and a state (e, z_dot, theta_dot, z) of the links among the pegs."""
    centres = rng.uniform(-spread / 2, spread / 2, (pegs, 2))
    rows = tuple(map(tuple, np.column_stack([centres, rng.uniform(0.05, 0.4, pegs)])))
    params = SnakeParameters(m=rng.uniform(0.5, 2, n), l=rng.uniform(0.1, 2.5, n), c_t=np.ones(n),
                             c_n=np.ones(n))
    ground = GroundSettings(pegs=rows, body_radius=rng.uniform(0.0, 0.3))
    near = centres[rng.integers(0, pegs, n)] if pegs else np.zeros((n, 2))
    z = (near + rng.normal(0, 0.6, (n, 2))) @ np.array([1, 1j])
    e = np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    return params, ground, (e, rng.normal(0, 1, n) + 1j * rng.normal(0, 1, n), rng.normal(0, 2, n), z)


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(2, 16), pegs=st.integers(0, 120),
       spread=st.floats(0.5, 80.0))
def test_the_numpy_sweep_sums_the_contacts_of_a_scan_of_every_pair(seed, n, pegs, spread):
    params, settings_, (e, z_dot, theta_dot, z) = field_case(np.random.default_rng(seed), n, pegs, spread)
    ground = GroundContact(params, settings_)
    got, want = ground.contacts(e, z_dot, theta_dot, z, where=True), scan_contacts(ground, e, z_dot, theta_dot, z)
    assert got[2] == want[2]
    for a, b in zip(got[:2] + got[3:], want[:2] + want[3:]):
        assert np.array_equal(a, b)


def test_the_sweep_computes_only_the_pairs_a_box_around_each_link_holds():
    """Among 400 pegs over 40 m x 40 m, six links of half length 1 m see a few pegs each."""
    params, settings_, (_, _, _, z) = field_case(np.random.default_rng(7), 6, 400, 40.0)
    links, pegs = GroundContact(params, settings_).near_pairs(z)
    assert 0 < links.size < 0.05 * 6 * 400


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    from plant_fmu import spec
    return compiled_kernel(tmp_path_factory, kernel, spec)


@pytest.mark.parametrize("seed", range(12))
def test_the_kernels_grid_sums_the_contacts_of_a_scan_bit_for_bit(lib, seed):
    """kernel.c's dq/dt with its grid equals that with one cell of every peg (the scan of every
    peg by ascending index), in every bit."""
    rng = np.random.default_rng(seed)
    n, pegs = int(rng.integers(3, 14)), int(rng.integers(1, 300))
    params, settings_, _ = field_case(rng, n, pegs, float(rng.uniform(2, 60)))
    model = SnakeModel(params, ground=settings_.law_class())
    grid, scan = kernel.indexed(lib, kernel.pack(model)), kernel.indexed(lib, kernel.pack(model), cells=1)
    assert pegs < 8 or not np.array_equal(grid, scan)              # more than one cell
    work = np.zeros(lib.snake_work_size(n))
    for _ in range(20):                                  # states among the pegs
        centre = np.array(settings_.pegs[rng.integers(0, pegs)][:2])
        q = model.initial_state(rng.uniform(-1, 1, n), rng.normal(0, 1, n), centre + rng.normal(0, 1, 2),
                                rng.normal(0, 0.5, 2))
        u = rng.normal(0, 3, n - 1)
        out = [np.zeros(model.state_size), np.zeros(model.state_size)]
        for packed, o in zip((grid, scan), out):
            lib.snake_rhs(double_pointer(packed), double_pointer(q), double_pointer(u), double_pointer(o),
                          double_pointer(work))
        assert np.array_equal(out[0], out[1], equal_nan=True)
