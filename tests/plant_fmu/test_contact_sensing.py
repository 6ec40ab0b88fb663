"""Contact sensing: the pegs' force on each link in the link's frame and
where on its axis it acts, in both flavours. Checked against the geometry of a single contact,
against the total contact force (the per-link forces, rotated back, must sum to it) and against
the friction bound at a contact (|tangential| <= contact_mu |normal| per peg, so per link with
one peg)."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.master import simulate
from tests.fmu_framework.test_model_exchange import cs_slave

N_LINKS = 6
SENSED = ("contact_force_t", "contact_force_n", "contact_position")


def sensed(names=SENSED):
    return [f"{k}[{i}]" for k in names for i in range(1, N_LINKS + 1)]


@pytest.mark.parametrize("flavour", ["plant", "pythonfmu_plant"])
def test_one_peg_ahead_of_a_links_centre_is_sensed_where_it_touches(built, flavour):
    """A straight snake sliding sideways (+y) onto one peg 0.3 m ahead of link 3's centre: at
    the first contact, link 3 alone senses it, at 0.3 m along its axis (within 1e-3: the link
    turns by well under a milliradian before it touches), pushed across it towards -y, its
    tangential part within the Coulomb bound contact_mu |f_n|."""
    path = built[flavour]
    straight = cs_slave(path, {})
    x3 = straight.getReal([straight.vr["x[3]"]])[0]
    straight.freeInstance()
    start = {"w_y_dot_start": 1.0, "peg_count": 1, "peg_x[1]": x3 + 0.3, "peg_y[1]": 0.25, "peg_r[1]": 0.1,
             "integrator": 1, **{f"c_n[{i}]": 1.0 for i in range(1, N_LINKS + 1)}}
    s = cs_slave(path, start)
    names = sensed()
    refs = [s.vr[n] for n in names]
    for k in range(100):
        y = dict(zip(names, s.getReal(refs)))
        if y["contact_force_n[3]"] != 0.0:
            break
        assert all(v == 0.0 for v in y.values()), k
        s.doStep(k * 0.01, 0.01)
    else:
        pytest.fail("the snake never reached the peg")
    mu = s.getReal([s.vr["contact_mu"]])[0]
    assert abs(y["contact_position[3]"] - 0.3) <= 1e-3
    assert y["contact_force_n[3]"] < 0.0
    assert abs(y["contact_force_t[3]"]) <= mu * abs(y["contact_force_n[3]"]) + 1e-12
    assert all(v == 0.0 for n, v in y.items() if not n.endswith("[3]"))


@pytest.mark.parametrize("archive", ["ssp", "pythonfmu_ssp"])
def test_the_links_forces_rotated_back_sum_to_the_total_contact_force(built, archive):
    """peg_field, 5 s: sum_i e_i (f_t,i + i f_n,i) = contact_force_x + i contact_force_y to 1e-12
    of the largest force; every position within +-l; 0 where a link has no contact."""
    r = simulate(built[archive], "peg_field", stop_time=5.0)
    col = lambda name: np.array([r[f"plant.{name}[{i}]"] for i in range(1, N_LINKS + 1)])
    local = col("contact_force_t") + 1j * col("contact_force_n")
    total = r["plant.contact_force_x"] + 1j * r["plant.contact_force_y"]
    assert np.max(np.abs(total)) > 10.0                       # the pegs are touched
    assert np.max(np.abs((np.exp(1j * col("theta")) * local).sum(axis=0) - total)) <= 1e-12 * np.max(np.abs(total))
    position, normal = col("contact_position"), col("contact_force_n")
    assert np.all(np.abs(position) <= 1.0)                    # l = 1 m in peg_field
    assert np.all(position[(normal == 0.0) & (col("contact_force_t") == 0.0)] == 0.0)


def test_without_pegs_the_sensing_reads_zero(built):
    r = simulate(built["ssp"], "closed_loop", stop_time=1.0)
    assert all(np.all(r[f"plant.{n}"] == 0.0) for n in sensed())
