"""The contact-aware gait (controller_fmu/snake_controller/contact_gait.py), rule by rule against
computations made here from its equations and from the snake's geometry; the C kernel equals
the numpy controller in test_kernel.py (both gaits), so these rules hold for both flavours.

* gait_mode = 0 is the paper's serpenoid whatever the contact inputs: every output is the same
  as with no contact (bit for bit), for random contacts.
* rule 1: omega = beta max(v, 0) / link_length + omega0 (+ C_v with the outer loop).
* rule 2: the bend rho_j = clip(r_j + r_{j+1}) with r_i = sigma f_n w_i, and its sign is the
  geometry's: the relieved link moves away from the peg (its centre leaves the chord of its
  neighbours on the side away from the peg).
* rule 3: the jam offset starts after jam_time of slowness, lasts jam_turn_time, alternates.
* the FMUs: an unknown gait_mode is refused naming it (both flavours), the contact gait as Model
  Exchange is refused with its reason, an archive that selects it without the contact
  connections warns.
"""
from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import warnings

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from controller_fmu.snake_controller.contact_gait import JAM_FILTER_TIME, link_headings
from controller_fmu.snake_controller.controller import ControllerSettings, HierarchicalController
from cosim.instance import SimulationError
from cosim.notices import ConnectionWarning

K = 5
CONTACT = ControllerSettings(gait_mode=1, outer_loop=False, alpha=0.8, omega0=0.2, Kp_phi=100.0,
                             Kd_phi=18.0, contact_relief=0.01, contact_force_limit=50.0,
                             reflex_max=1.0, jam_speed=0.05, jam_time=0.3, jam_offset=0.4,
                             jam_turn_time=0.5)


def evaluate(settings, phi, v=0.3, xi=0.0, contact=None):
    """(u, phi_ref, omega, gamma) of a fresh controller at phase 0."""
    c = HierarchicalController(len(phi), dataclasses.replace(settings))
    u, phi_ref, omega, gamma, _ = c.evaluate(np.asarray(phi, float), np.zeros(len(phi)), xi, v,
                                             0.0, contact)
    return u.copy(), phi_ref.copy(), omega, gamma


@pytest.mark.parametrize("outer_loop", [False, True])
def test_the_papers_gait_ignores_the_contact_inputs(outer_loop):
    rng = np.random.default_rng(1)
    settings = ControllerSettings(outer_loop=outer_loop)
    for _ in range(50):
        phi = rng.uniform(-1, 1, K)
        contact = (rng.uniform(-100, 100, K + 1), rng.uniform(-100, 100, K + 1))
        with_contact = evaluate(settings, phi, contact=contact)
        without = evaluate(settings, phi)
        for a, b in zip(with_contact, without):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("v", [-0.4, 0.0, 0.25, 1.3])
def test_the_phase_follows_the_body(v):
    """Rule 1: a body advancing one link_length moves the wave back one beta."""
    s = CONTACT
    _, _, omega, _ = evaluate(s, np.zeros(K), v=v)
    assert omega == pytest.approx(s.beta * max(v, 0.0) / s.link_length + s.omega0, rel=1e-15)
    closed = dataclasses.replace(s, outer_loop=True, v_ref=0.6, Kp_v=0.5, Ki_v=0.0, Kd_v=0.0)
    _, _, omega, _ = evaluate(closed, np.zeros(K), v=v)
    assert omega == pytest.approx(s.beta * max(v, 0.0) / s.link_length + s.omega0 + 0.5 * (0.6 - v),
                                  rel=1e-14)


@pytest.mark.parametrize("v", [-0.4, 0.0, 0.25, 1.3])
def test_without_phase_following_the_wave_runs_at_the_fixed_rate(v):
    """Rule 1 switched off (phase_following false): omega = omega0 whatever the body's speed,
    with the speed loop's part on top; the relief reflex stays on."""
    s = dataclasses.replace(CONTACT, phase_following=False)
    assert evaluate(s, np.zeros(K), v=v)[2] == s.omega0
    closed = dataclasses.replace(s, outer_loop=True, v_ref=0.6, Kp_v=0.5, Ki_v=0.0, Kd_v=0.0)
    assert evaluate(closed, np.zeros(K), v=v)[2] == pytest.approx(s.omega0 + 0.5 * (0.6 - v), rel=1e-14)
    contact = (np.r_[np.zeros(K), -30.0], np.r_[np.zeros(K), -40.0])       # resisting: relieved
    assert not np.array_equal(evaluate(s, np.zeros(K), v=v, contact=contact)[1], evaluate(s, np.zeros(K), v=v)[1])


def test_the_link_headings_are_the_links_angles_to_their_mean():
    rng = np.random.default_rng(2)
    phi = rng.uniform(-1, 1, K)
    theta = np.concatenate(([0.7], 0.7 - np.cumsum(phi)))      # theta_{i+1} = theta_i - phi_i
    assert np.allclose(link_headings(phi), theta - theta.mean(), atol=1e-15)


def relief_of(f_t, f_n, phi=None, settings=CONTACT):
    """rho (phi_ref minus the serpenoid without contact) for the forces on the links."""
    phi = np.zeros(K) if phi is None else phi
    _, with_contact, _, _ = evaluate(settings, phi, contact=(np.asarray(f_t, float), np.asarray(f_n, float)))
    _, without, _, _ = evaluate(settings, phi, contact=(np.zeros(K + 1), np.zeros(K + 1)))
    return with_contact - without


def test_a_propelling_contact_is_kept_and_a_resisting_one_relieved():
    """A straight snake along its heading (delta = 0): the thrust of a force is its f_t. A peg on
    the left (f_n = -4) pushing forward (f_t = +3) is kept; pushing back (f_t = -3) it is relieved
    with weight 3/5 (the cosine of the force to straight back); past 50 N everything is relieved
    by the excess too."""
    zero = np.zeros(K + 1)
    link = 2                                          # the third link: joints 2 and 3 (index 1, 2)
    f_n = zero.copy()
    f_n[link] = -4.0
    forward, back = zero.copy(), zero.copy()
    forward[link], back[link] = 3.0, -3.0
    assert np.array_equal(relief_of(forward, f_n), np.zeros(K))
    r = CONTACT.contact_relief * -4.0 * (3.0 / 5.0)
    expected = np.zeros(K)
    expected[link - 1] = expected[link] = r
    assert np.allclose(relief_of(back, f_n), expected, rtol=1e-12, atol=1e-15)
    hard_n = zero.copy()
    hard_n[link] = -80.0                              # |F| = 80 N, 30 N past the limit
    r = CONTACT.contact_relief * -80.0 * (30.0 / 80.0)
    expected[link - 1] = expected[link] = r
    assert np.allclose(relief_of(zero, hard_n), expected, rtol=1e-12, atol=1e-15)


def chain(phi):
    """Centres of the links of a chain of unit half-length links with joint angles phi."""
    theta = np.concatenate(([0.0], -np.cumsum(phi)))
    ends = np.concatenate(([0j], np.cumsum(2.0 * np.exp(1j * theta))))
    return (ends[:-1] + ends[1:]) / 2.0, theta


@pytest.mark.parametrize("side", [-1.0, 1.0])
@pytest.mark.parametrize("link", [1, 2, 3])
def test_the_relieved_link_moves_away_from_its_peg(side, link):
    """Geometry, not the formula: the peg on the link's left (side +1, it pushes the link to its
    right: f_n < 0) or right; resisting (pushing back). The relief bends the chain so that the
    link's centre moves, relative to its neighbours' centres, to the side away from the peg."""
    f_t, f_n = np.zeros(K + 1), np.zeros(K + 1)
    f_t[link], f_n[link] = -5.0, -side * 5.0
    rho = relief_of(f_t, f_n)
    centres, theta = chain(rho)
    bulge = centres[link] - (centres[link - 1] + centres[link + 1]) / 2.0
    left = 1j * np.exp(1j * theta[link])               # the link's +n
    assert side * (bulge * left.conjugate()).real < -1e-3


def test_the_bend_is_limited():
    settings = dataclasses.replace(CONTACT, reflex_max=0.2)
    f = np.full(K + 1, -500.0)
    rho = relief_of(f, f, settings=settings)
    assert np.max(np.abs(rho)) == pytest.approx(0.2, rel=1e-15)


def test_a_jam_turns_the_snake_alternately_and_for_jam_turn_time():
    """At v = 0 from the start the filtered speed stays 0 < jam_speed: the first jam is declared
    at the first step where jam_time has passed, the offset +jam_offset holds jam_turn_time,
    then a new jam turns it by -jam_offset. With v = 1 m/s the filtered speed 1 - exp(-t/2 s)
    passes jam_speed after 0.1 s and no jam comes."""
    h = 0.01
    s = dataclasses.replace(CONTACT)
    c = HierarchicalController(K, s)
    gammas = []
    for _ in range(300):
        evaluated = c.evaluate(np.zeros(K), np.zeros(K), 0.0, 0.0, 0.0, None)
        gammas.append(evaluated[3])
        c.advance_from(evaluated, h)
    gammas = np.array(gammas)
    first = int(np.argmax(gammas != 0.0))
    slow_steps = math.ceil(s.jam_time / h - 1e-9)
    assert first == slow_steps                         # the offset shows at the next sample
    turn = int(round(s.jam_turn_time / h))
    assert np.all(gammas[first:first + turn] == s.jam_offset)
    second = first + turn + int(np.argmax(gammas[first + turn:] != 0.0))
    assert second - (first + turn) == slow_steps
    assert gammas[second] == -s.jam_offset
    c.reset()
    for _ in range(300):
        evaluated = c.evaluate(np.zeros(K), np.zeros(K), 0.0, 1.0, 0.0, None)
        assert evaluated[3] == 0.0
        c.advance_from(evaluated, h)
    assert c.jam.state["speed_filter"] == pytest.approx(1.0 - (1.0 - h / JAM_FILTER_TIME) ** 300, rel=1e-12)


@pytest.mark.parametrize("value", [2, -1])
def test_an_unknown_gait_mode_is_refused_naming_it(flavoured, value):
    """By the FMU itself (the master sets it and the FMU answers an error naming it: both
    flavours), and by the CLI in one line with exit 2."""
    from cosim.master import simulate
    flavour, build = flavoured
    with pytest.raises((ValueError, SimulationError), match=rf"gait_mode={value}\b"):
        simulate(build["ssp"], "closed_loop", start_values={"controller.gait_mode": value}, stop_time=0.1)
    done = subprocess.run([sys.executable, "-m", "snake_cli", "run", str(build["ssp"]), "--stop", "0.1",
                           "-v", f"controller.gait_mode={value}"], capture_output=True, text=True)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and f"gait_mode={value}" in done.stderr


def test_the_contact_gait_is_refused_as_model_exchange_with_its_reason(built):
    if built["flavour"] != "native":
        pytest.skip("Model Exchange is the native flavour's")
    messages = []
    with pytest.raises(FMICallException, match="fmi2NewDiscreteStates|fmi2ExitInitializationMode|fmi2EnterEventMode"):
        fmpy.simulate_fmu(str(built["controller"]), fmi_type="ModelExchange", stop_time=0.1,
                          start_values={"gait_mode": 1},
                          logger=lambda *args: messages.append(str(args[-1])), debug_logging=False)
    text = " ".join(messages)
    assert "gait_mode=1" in text and "no Model Exchange form" in text, text


def test_selecting_the_contact_gait_without_its_connections_warns(ssp_path, obstacle_ssp):
    from cosim.master import simulate
    with pytest.warns(ConnectionWarning, match=r"contact_force_t\[1\.\.6\], contact_force_n\[1\.\.6\]"):
        result = simulate(ssp_path, "closed_loop", start_values={"controller.gait_mode": 1}, stop_time=0.2)
    assert any("gait_mode = 1 reads them" in w for w in result.meta["warnings"])
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConnectionWarning)
        simulate(obstacle_ssp, stop_time=0.2)
        simulate(ssp_path, "closed_loop", stop_time=0.2)
