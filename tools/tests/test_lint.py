"""The function-length check of `make lint`: what it counts and what the baseline allows."""

from __future__ import annotations

from pathlib import Path

from brace_tools.lint import function_length as fl


def write_function(root: Path, rel: str, name: str, body_lines: int) -> None:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    body = "".join(f"    x += {i};\n" for i in range(body_lines))
    with path.open("a") as fh:
        fh.write(f"int {name}(int x) {{\n{body}    return x;\n}}\n\n")


def test_length_counts_from_the_name_to_the_closing_brace(tmp_path: Path) -> None:
    write_function(tmp_path, "firmware/core/a.c", "short_one", 10)
    write_function(tmp_path, "firmware/core/a.c", "long_one", 70)
    found = {f.name: f.length for f in fl.functions(root=tmp_path)}
    assert found == {"short_one": 13, "long_one": 73}


def test_functions_over_the_limit_fail_and_the_rest_pass(tmp_path: Path) -> None:
    write_function(tmp_path, "host/src/m/b.cpp", "long_one", 70)
    write_function(tmp_path, "host/src/m/b.cpp", "at_the_limit", 57)
    write_function(tmp_path, "host/src/m/b.cpp", "fine", 40)
    assert [f.name for f in fl.too_long(root=tmp_path)] == ["long_one"]


def test_files_outside_the_checked_folders_are_not_counted(tmp_path: Path) -> None:
    write_function(tmp_path, "host/tests/t.cpp", "long_test", 90)
    write_function(tmp_path, "firmware/core/c.h", "in_header", 65)
    assert [f.name for f in fl.too_long(root=tmp_path)] == ["in_header"]


def test_no_function_of_the_tree_is_over_the_limit() -> None:
    assert [(f.path, f.name, f.length) for f in fl.too_long()] == []
