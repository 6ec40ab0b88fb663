"""``snake-cosim info``: an archive's sets (the default marked), components and variables, or
an FMU's, read back against the archive's own files; what is neither is refused in one line."""
from __future__ import annotations

import subprocess
import sys
import zipfile

from lxml import etree


def cli(*args):
    return subprocess.run([sys.executable, "-m", "ssp", *map(str, args)], capture_output=True, text=True, timeout=120)


def test_info_lists_the_sets_with_the_default_marked_the_components_and_every_variable(ssp_path):
    from fmpy import read_model_description
    proc = cli("info", ssp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    with zipfile.ZipFile(ssp_path) as z:
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
        bound = {b.get("source") for b in ssd.iter("{*}ParameterBinding")}     # one set, per component
        components = {c.get("name"): c.get("source") for c in ssd.iter("{*}Component")}
        for name, source in components.items():
            assert f"  {name}: {source}" in lines
            md = read_model_description(z.open(source))
            section = lines.index(f"variables of {name} ({len(md.modelVariables)}):")
            listed = [ln.split()[0] for ln in lines[section + 3:section + 3 + len(md.modelVariables)]]
            assert listed == [v.name for v in md.modelVariables]
    default = [ln.strip()[2:] for ln in lines if ln.startswith("  * ")]
    assert len(default) == 1 and bound == {f"resources/{default[0]}_{name}.ssv" for name in components}


def test_info_of_an_fmu_names_its_model_version_interfaces_and_variables(built):
    proc = cli("info", built["controller"])
    assert proc.returncode == 0, proc.stderr
    assert "model: SnakeController, FMI 2.0" in proc.stdout and "interfaces: co-simulation" in proc.stdout
    row = next(ln for ln in proc.stdout.splitlines() if ln.split()[:1] == ["phi[1]"])
    assert row.split()[1:4] == ["input", "Real", "rad"]


def test_what_is_neither_an_archive_nor_an_fmu_is_refused_in_one_line(tmp_path):
    text, bare = tmp_path / "a.csv", tmp_path / "b.zip"
    text.write_text("time\n0\n")
    with zipfile.ZipFile(bare, "w") as z:
        z.writestr("x.txt", "x")
    for path, said in ((text, "it is no zip file"), (bare, "no SystemStructure.ssd"),
                       (tmp_path / "absent.ssp", "does not exist")):
        proc = cli("info", path)
        lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")]
        assert proc.returncode == 2 and len(lines) == 1 and said in lines[0], proc.stderr
