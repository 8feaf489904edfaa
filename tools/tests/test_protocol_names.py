"""protocol/gen_names.py: every constant of every .lcm file is read, every enumeration gets a table
of its names, and a lookup of a value the definition does not have is told apart (NULL)."""

from __future__ import annotations

import importlib
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from brace_tools.paths import PROTOCOL

LCM_FILES = sorted((PROTOCOL / "lcm").glob("*.lcm"))


def _load_generator():
    spec = importlib.util.spec_from_file_location("gen_names", PROTOCOL / "gen_names.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["gen_names"] = module
    spec.loader.exec_module(module)
    return module


gen = _load_generator()


@pytest.mark.parametrize("path", LCM_FILES, ids=lambda p: p.stem)
def test_every_constant_lcm_gen_knows_is_read(path: Path) -> None:
    """The generator's parser and lcm-gen (its Python classes) agree on each struct's constants."""
    consts = gen.parse_consts(path.read_text(encoding="utf-8"), str(path))
    ours = {(name, value) for _struct, _typ, pairs in consts for name, value in pairs}
    cls = getattr(importlib.import_module(f"brace.{path.stem}"), path.stem)
    theirs = {(k, v) for k, v in vars(cls).items() if k.isupper() and isinstance(v, int)}
    assert ours == theirs


def test_every_enumeration_constant_has_its_name_in_the_header() -> None:
    groups = [g for p in LCM_FILES for g in gen.parse_lcm(p.read_text(encoding="utf-8"), str(p))]
    text = gen.render(groups)
    assert len(groups) >= 7  # command_t, link_ack_t, STATE_, FAULT_, plan_status_t, ROLE_, ESTOP_
    for g in groups:
        assert f"#define {g.c_name.upper()}_NAME_COUNT {len(g.constants)}u" in text
        assert f"static inline const char *{g.c_name}_name(int64_t value)" in text
        for name, value in g.constants:
            assert f'{{{value}, "{name[len(g.prefix) :]}"}},' in text
    names = {g.c_name for g in groups}
    assert {"brace_command_t", "brace_link_ack_t", "brace_controller_status_t_fault"} <= names


def test_a_shared_prefix_names_the_lookup_and_leaves_the_names() -> None:
    (state,) = gen.parse_lcm("package p; struct s_t { const int8_t STATE_A = 0, STATE_B_C = 1; int8_t x; }")
    assert state.prefix == "STATE_" and state.c_name == "p_s_t_state"
    assert state.names() == [(0, "A"), (1, "B_C")]
    (ops,) = gen.parse_lcm("package p; struct o_t { const int8_t GO = 0, GO_ON = 1; }")
    assert ops.prefix == "" and ops.c_name == "p_o_t"


def test_single_constants_and_floats_are_no_enumeration() -> None:
    text = "package p; struct s_t { const int16_t VERSION = 2; const double X = 1.5, Y = 2.5; }"
    assert gen.parse_lcm(text) == []


def test_a_constant_it_cannot_read_is_an_error_naming_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad_t.lcm"
    bad.write_text("package p; struct bad_t { const int8_t A = 0, B = FOO; }")
    out = tmp_path / "names.h"
    assert gen.main([str(out), str(bad)]) == 1
    assert not out.exists()


def test_the_generated_header_compiles_and_returns_null_for_an_unknown_value(tmp_path: Path) -> None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    assert gen.main([str(tmp_path / "brace_names.h"), *map(str, LCM_FILES)]) == 0
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "brace_names.h"\n'
        "int main(void) {\n"
        "    const char *unknown = brace_command_t_name(42);\n"
        '    printf("%s %s %s\\n", brace_command_t_name(10), brace_controller_status_t_fault_name(64),\n'
        '           unknown == NULL ? "null" : unknown);\n'
        "    return 0;\n}\n"
    )
    exe = tmp_path / "main"
    flags = ["-std=c11", "-Wall", "-Wextra", "-Werror", "-Wconversion", "-Wshadow", "-Wmissing-prototypes"]
    subprocess.run([cc, *flags, "-I", str(tmp_path), str(tmp_path / "main.c"), "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["KEEPALIVE", "TICK_OVERRUN", "null"]
