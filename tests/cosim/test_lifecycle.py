"""FMU lifecycle: FMU state get/set/serialize round-trips bit for bit, fmi2Reset, independent
instances, and no memory growth over many instantiate/free cycles."""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.instance import FmuInstance
from fmu_framework.build import build_fmu
from plant_fmu.spec import SPEC
from ssp.wiring import DEFAULT_EXPERIMENT
from tests.helpers import get

pytestmark = pytest.mark.slow

H = 0.01
CONN = ([f"phi[{i}]" for i in range(1, 6)] + [f"phi_dot[{i}]" for i in range(1, 6)] + ["xi", "v"])
U = [f"u[{i}]" for i in range(1, 6)]
RECORD = ["w_x", "w_y", "xi", "v"] + [f"theta[{i}]" for i in range(1, 7)]


class Pair:
    """Plant and controller stepped in the project master's Gauss-Seidel order."""

    def __init__(self, built, workdir):
        self.plant = FmuInstance("plant", built["plant"], workdir)
        self.ctrl = FmuInstance("controller", built["controller"], workdir)
        for inst in (self.plant, self.ctrl):
            inst.fmu.setupExperiment(startTime=0.0)
            inst.fmu.enterInitializationMode()
            inst.fmu.exitInitializationMode()
        self.t = 0.0

    def step(self):
        y = get(self.plant, *CONN)
        self.ctrl.fmu.setReal([self.ctrl.variables[n].valueReference for n in CONN], list(y))
        u = get(self.ctrl, *U)
        self.plant.fmu.setReal([self.plant.variables[n].valueReference for n in U], list(u))
        self.ctrl.fmu.doStep(self.t, H)
        self.plant.fmu.doStep(self.t, H)
        self.t += H
        return get(self.plant, *RECORD)

    def run(self, k):
        return np.array([self.step() for _ in range(k)])

    def save(self):
        return self.t, self.plant.fmu.getFMUstate(), self.ctrl.fmu.getFMUstate()

    def restore(self, saved):
        self.t, ps, cs = saved
        self.plant.fmu.setFMUstate(ps)
        self.ctrl.fmu.setFMUstate(cs)

    def close(self):
        self.plant.close()
        self.ctrl.close()


@pytest.fixture
def pair(built):
    p = Pair(built, tempfile.mkdtemp(prefix="snake_pair_"))
    yield p
    p.close()


def test_rollback_to_a_saved_state_equals_the_uninterrupted_run(pair):
    pair.run(150)
    saved = pair.save()
    straight_on = pair.run(200)
    pair.restore(saved)
    again = pair.run(200)
    np.testing.assert_array_equal(again, straight_on)
    assert np.ptp(straight_on[:, 0]) > 0.5          # the snake moved meanwhile


def test_serialized_state_round_trips_exactly(pair):
    pair.run(120)
    t, ps, cs = pair.save()
    blobs = (pair.plant.fmu.serializeFMUstate(ps), pair.ctrl.fmu.serializeFMUstate(cs))
    reference = pair.run(100)
    pair.restore((t, pair.plant.fmu.deSerializeFMUstate(blobs[0]),
                  pair.ctrl.fmu.deSerializeFMUstate(blobs[1])))
    np.testing.assert_array_equal(pair.run(100), reference)


def test_reset_returns_to_the_initial_state(built, pair):
    first = pair.run(80)
    for inst in (pair.plant, pair.ctrl):
        inst.fmu.reset()
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.exitInitializationMode()
    pair.t = 0.0
    np.testing.assert_array_equal(pair.run(80), first)


def test_two_plant_instances_stay_independent(built):
    workdir = tempfile.mkdtemp(prefix="snake_two_")

    def solo(m2, u1, steps=100, inst=None):
        own = inst is None
        inst = inst or FmuInstance(f"p{m2}", built["plant"], workdir)
        return inst, own

    def drive(insts, settings):
        for inst, (m2, u1) in zip(insts, settings):
            inst.fmu.setupExperiment(startTime=0.0)
            inst.fmu.enterInitializationMode()
            inst.set_value("m[2]", m2)
            inst.fmu.exitInitializationMode()
            inst.fmu.setReal([inst.variables["u[1]"].valueReference], [u1])
        out = [[] for _ in insts]
        for k in range(100):
            for j, inst in enumerate(insts):      # interleaved calls
                inst.fmu.doStep(k * H, H)
                out[j].append(get(inst, "theta[1]", "w_x", "phi[1]"))
        return [np.array(o) for o in out]

    a, b = FmuInstance("a", built["plant"], workdir), FmuInstance("b", built["plant"], workdir)
    together = drive([a, b], [(1.0, 2.0), (3.0, -1.0)])
    a.close(), b.close()
    for j, setting in enumerate([(1.0, 2.0), (3.0, -1.0)]):
        alone = FmuInstance(f"alone{j}", built["plant"], workdir)
        np.testing.assert_array_equal(drive([alone], [setting])[0], together[j])
        alone.close()
    assert not np.allclose(together[0], together[1])


def _rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def _cycle_growth(built, cycles):
    """Resident memory before/after ``cycles`` instantiate/initialise/step/free cycles of the
    plant, after 50 warm-up cycles that load everything once."""
    workdir = tempfile.mkdtemp(prefix="snake_cycles_")
    template = FmuInstance("template", built["plant"], workdir)   # unzipped once
    unzipdir = template.unzipdir
    template.close()
    from fmpy.fmi2 import FMU2Slave

    def cycle():
        fmu = FMU2Slave(guid=template.md.guid, unzipDirectory=unzipdir,
                        modelIdentifier="SnakePlant", instanceName="cycle")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.doStep(0.0, H)
        fmu.terminate()
        fmu.freeInstance()

    for _ in range(50):
        cycle()
    before = _rss_bytes()
    for _ in range(cycles):
        cycle()
    return before, _rss_bytes()


def test_instantiate_free_leak_stays_at_pythonfmus_own(built):
    """pythonfmu 0.7.0 runs the slave script again at every fmi2Instantiate (it evaluates the
    file to find the class) and keeps what it defined: ~20 KB per cycle here, nothing of
    ours (the slave instance itself is freed). This guards against leaks of our own on top:
    growth per cycle must stay below 100 KB."""
    before, after = _cycle_growth(built, 200)
    assert (after - before) / 200 < 100e3


def _500_cycles(plant):
    """Measured in a fresh process (a host that only runs the FMU), so that the 10 % is of the
    memory such a host has, not of this test session's."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); "
            "from tests.cosim.test_lifecycle import _cycle_growth; "
            "print(*_cycle_growth({'plant': sys.argv[2]}, 500))")
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", code, str(root), str(plant)],
                         capture_output=True, text=True, check=True).stdout.split()
    return map(int, out[-2:])


def _wrapper_of(fmu) -> str:
    with zipfile.ZipFile(fmu) as z:
        return json.loads(z.read("resources/fmu_build.json"))["wrapper"]["binary"]


@pytest.fixture(scope="module")
def pythonfmu_plant(tmp_path_factory):
    """The plant with pythonfmu's own FMI binary (``wrapper="pythonfmu"``)."""
    return build_fmu(SPEC, tmp_path_factory.mktemp("pythonfmu") / "SnakePlant.fmu", 6,
                     DEFAULT_EXPERIMENT, wrapper="pythonfmu")


def test_500_instantiate_free_cycles_grow_memory_by_less_than_10_percent(built):
    """With the project's wrapper (fmu_framework.wrapper, patch 6: the strings pythonfmu made
    per fmi2Instantiate are released) the cycles keep the pythonfmu flavour's memory."""
    if _wrapper_of(built["pythonfmu_plant"]) != "patched":
        pytest.skip("this build carries pythonfmu's own wrapper (no C++ compiler at build time)")
    before, after = _500_cycles(built["pythonfmu_plant"])
    assert after < 1.10 * before


@pytest.mark.xfail(strict=True, reason="pythonfmu 0.7.0's own wrapper keeps what it makes at "
                                       "every fmi2Instantiate (~20 KB per cycle)")
def test_500_cycles_with_pythonfmus_own_wrapper_grow_memory_by_less_than_10_percent(pythonfmu_plant):
    assert _wrapper_of(pythonfmu_plant) == "pythonfmu"
    before, after = _500_cycles(pythonfmu_plant)
    assert after < 1.10 * before
