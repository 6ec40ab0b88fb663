"""Every fact C and Python share is declared once, in Python, and generated into C
(the names, numbers and texts of the generated headers (each FMU's layout header, the
framework's fmu_messages.h) are taken from the generators themselves, and every hand-written
.c, .h and .py file is scanned for them. A hand-written copy fails the test."""
from __future__ import annotations

import io
import re
import string
import tokenize
from pathlib import Path

import pytest

from controller_fmu import spec as controller_spec
from controller_fmu.snake_controller import messages as controller_messages
from fmu_framework import table
from fmu_framework.native_build import messages_header
from guidance_fmu import spec as guidance_spec
from guidance_fmu.snake_guidance import messages as guidance_messages
from plant_fmu import spec as plant_spec
from plant_fmu.snake_plant import ground
from plant_fmu.snake_plant import messages as plant_messages

ROOT = Path(__file__).resolve().parents[1]
#: the generated headers, by the folder of the C code that includes them
GENERATED = {"plant_fmu": plant_spec.kernel_headers()["kernel_layout.h"],
             "controller_fmu": controller_spec.kernel_headers()["kernel_layout.h"],
             "guidance_fmu": guidance_spec.kernel_headers()["kernel_layout.h"],
             "fmu_framework": messages_header()}
#: the catalogues, with the module that declares each
CATALOGUES = {"plant_fmu/snake_plant/messages.py": plant_messages.MESSAGES,
              "controller_fmu/snake_controller/messages.py": controller_messages.MESSAGES,
              "guidance_fmu/snake_guidance/messages.py": guidance_messages.MESSAGES,
              "fmu_framework/table.py": table.MESSAGES}
#: hand-written code: the project's packages (not pythonfmu's C++ wrapper, not the tests)
PACKAGES = ("fmu_framework", "plant_fmu", "controller_fmu", "guidance_fmu", "ssp", "cosim", "studies",
            "snake_cli", "scripts")


#: scripts that quote the messages they expect, as the tests do (the hostile trial)
QUOTING = ("scripts/hostile_trial.py",)


def hand_written(*suffixes: str) -> list[Path]:
    return [p for package in PACKAGES for p in sorted((ROOT / package).rglob("*"))
            if p.suffix in suffixes and "pythonfmu_export" not in p.parts
            and p.relative_to(ROOT).as_posix() not in QUOTING]


def owned_names(text: str) -> set[str]:
    """The macro, enum and type names a generated header defines."""
    names = set(re.findall(r"#define (\w+)", text))
    for body in re.findall(r"enum \{([^}]*)\}", text):
        names |= {entry.split("=")[0].strip() for entry in body.split(",") if entry.strip()}
    return names | set(re.findall(r"\} (\w+);", text))


def c_code(path: Path) -> str:
    """A C file without its comments (a comment may name a generated fact)."""
    text = re.sub(r"/\*.*?\*/", " ", path.read_text(), flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


def test_the_generated_headers_define_what_the_scan_looks_for():
    """The scan below sees real facts (a generator that wrote nothing would pass it)."""
    assert {"MAX_ADAPTIVE_STEPS", "MAX_LATTICE_PEGS", "FLAG_STICTION", "PATCH_ROW", "OUT_CONTACT_COUNT",
            "FRICTION_LAWS_TABLE", "DP_A_TABLE", "KERNEL_C", "MSG_BLOW_UP"} <= owned_names(GENERATED["plant_fmu"])
    assert {"PHASE", "INNER", "HEADING_SIGN", "OUT_GAMMA_FF", "MSG_UNREACHABLE_CURVATURE"} <= \
        owned_names(GENERATED["controller_fmu"])
    assert {"LOS_CIRCLE", "LAW_ILOS", "PI", "MSG_FILLET_TOO_LARGE"} <= owned_names(GENERATED["guidance_fmu"])
    assert {"MSG_NOT_FINITE", "MSG_INVALID_STEP"} <= owned_names(GENERATED["fmu_framework"])


@pytest.mark.parametrize("path", hand_written(".c", ".h"), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_hand_written_c_file_defines_a_generated_name(path):
    owned = set().union(*(owned_names(text) for text in GENERATED.values()))
    code = c_code(path)
    defined = set(re.findall(r"#define (\w+)", code))
    for body in re.findall(r"enum \{([^}]*)\}", code):
        defined |= {entry.split("=")[0].strip() for entry in body.split(",") if entry.strip()}
    assert defined & owned == set()


def literal_pieces(template: str, shortest: int = 32) -> list[str]:
    """The literal text between a template's fields, where it is long enough to be telling (a
    shorter piece, such as " is invalid: it must be finite", is the house style many messages
    share, not one message)."""
    return [text for text, *_ in string.Formatter().parse(template) if len(text.strip()) >= shortest]


@pytest.mark.parametrize("path", hand_written(".c", ".h", ".py"), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_message_is_written_by_hand(path):
    """No text of a catalogue's message stands in code but in its catalogue."""
    own = path.relative_to(ROOT).as_posix()
    text = c_code(path) if path.suffix != ".py" else path.read_text()
    text = re.sub(r'"\s*\n\s*"', "", text)          # C's adjacent literals, joined
    found = [(module, key) for module, catalogue in CATALOGUES.items() if module != own
             for key, template in catalogue.items() for piece in literal_pieces(template) if piece in text]
    assert found == []


def python_numbers(path: Path) -> set:
    """The numeric literals of a Python file."""
    numbers = set()
    for token in tokenize.generate_tokens(io.StringIO(path.read_text()).readline):
        if token.type == tokenize.NUMBER:
            try:
                numbers.add(int(token.string.replace("_", ""), 0))
            except ValueError:
                continue
    return numbers


#: the Dormand-Prince tableau's distinctive numbers, with the one module that may write them
OWNED_NUMBERS = {n: "plant_fmu/snake_plant/model.py" for n in (19372, 6561, 25360, 64448, 17253, 339200)}
#: the limits, with the one module that assigns each (C gets them generated: the #define test)
OWNED_ASSIGNMENTS = {"MAX_ADAPTIVE_STEPS": "plant_fmu/snake_plant/model.py",
                     "MAX_LATTICE_PEGS": "plant_fmu/snake_plant/ground.py",
                     "MAX_COULOMB_POINTS": "plant_fmu/snake_plant/ground.py",
                     "KERNEL_CODES": "fmu_framework/table.py",
                     "FRICTION_LAW_TABLE": "plant_fmu/snake_plant/ground.py",
                     "HEADING_SIGN": "controller_fmu/snake_controller/heading.py"}


@pytest.mark.parametrize("path", hand_written(".c", ".h", ".py"), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_generated_number_or_law_name_is_written_by_hand(path):
    """The limits and codes are assigned in their declaring module alone, and the
    Dormand-Prince tableau's numbers stand there alone; C names no friction law and composes no
    flag from numbers."""
    own = path.relative_to(ROOT).as_posix()
    if path.suffix == ".py":
        found = {n for n in python_numbers(path) & set(OWNED_NUMBERS) if OWNED_NUMBERS[n] != own}
        assigned = {name for name, module in OWNED_ASSIGNMENTS.items()
                    if module != own and re.search(rf"^\s*{name}\s*=", path.read_text(), re.M)}
        assert (found, assigned) == (set(), set())
        return
    code = c_code(path)
    numbers = {int(n) for n in re.findall(r"\b\d+\b", code)}
    assert numbers & set(OWNED_NUMBERS) == set()
    assert [law.name for law in ground.FRICTION_LAW_TABLE if f'"{law.name}"' in code] == []
    assert not re.search(r"\?\s*[1248]\s*:\s*0\)\s*\|", code)          # (x ? 2 : 0) | ...
