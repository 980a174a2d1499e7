"""Tests that keep the documentation honest.

Each test reads a page (README.md, docs/*.md) and checks what it claims against
the code itself: the names and signatures of docs/api.md against
``inspect.signature``, its tables against ``dataclasses.fields`` and a real
``simulate`` run, the links against the file system, the README's code against
the interpreter, its shell commands against the real argparse parser, and the
``verify`` table quoted in docs/dynamics.md against the rows ``verify`` makes.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import dataclasses
import inspect
import io
import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

import biarticular
from biarticular import cli, control, dynamics, hill, model, reproduce, thelen, viz
from biarticular.scenario import Scenario
from biarticular.simulation import Result

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api.md"
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
NOT_RUN = "# not run by tests/test_docs.py"


# ---------------------------------------------------------------- markdown parsing
def fences(text: str) -> list[tuple[str, str]]:
    """(language, body) of every fenced code block."""
    return [
        (m.group(1), m.group(2)) for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.M | re.S)
    ]


def prose(text: str) -> str:
    """The text with fenced code blocks blanked out."""
    return re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)


def headings(text: str) -> list[str]:
    return [m.group(2).strip() for m in re.finditer(r"^(#{1,6})\s+(.*)$", prose(text), re.M)]


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces -> '-'."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def anchors(text: str) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for h in headings(text):
        s = slug(h)
        out.add(s if s not in seen else f"{s}-{seen[s]}")
        seen[s] = seen.get(s, 0) + 1
    return out


def section(text: str, title: str) -> str:
    """The text from the heading ``title`` to the next heading of the same or higher level."""
    m = re.search(rf"^(#+)\s+{re.escape(title)}\s*$", text, re.M)
    assert m, f"docs/api.md has no heading {title!r}"
    level = len(m.group(1))
    rest = text[m.end() :]
    end = re.search(rf"^#{{1,{level}}}\s", rest, re.M)
    return rest[: end.start()] if end else rest


def table_rows(text: str) -> list[list[str]]:
    """Cells of the first Markdown table in ``text`` (header and rule dropped)."""
    rows = []
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            rows.append(cells)
        elif rows:
            break
    assert len(rows) > 2, "expected a table with a header, a rule and rows"
    return rows[2:]


def code_name(cell: str) -> str:
    m = re.fullmatch(r"`([^`]+)`.*", cell)
    assert m, f"expected a `name` in the first column, got {cell!r}"
    return m.group(1)


# ------------------------------------------------------------------- api.md
API_TEXT = API.read_text(encoding="utf-8")


def split_top(params: str) -> list[str]:
    """Split a parameter list at commas outside (), [], {}, <> and quotes."""
    out, depth, cur, quote = [], 0, "", None
    for ch in params:
        if quote:
            cur += ch
            if ch == quote:
                quote = None
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "([{<":
            depth += 1
        elif ch in ")]}>":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
            continue
        cur += ch
    if cur.strip():
        out.append(cur.strip())
    return out


def _inside_parentheses(text: str) -> str | None:
    """The text inside the parentheses ``text`` opens with, or None if they never close."""
    depth = 0
    for i, ch in enumerate(text):
        depth += {"(": 1, ")": -1}.get(ch, 0)
        if depth == 0:
            return text[1:i]
    return None


def documented_signatures() -> dict[str, list[tuple[str, str | None]]]:
    """qualified name -> [(parameter, default text or None)] from ```text blocks of api.md."""
    sigs = {}
    for lang, body in fences(API_TEXT):
        if lang != "text":
            continue
        for line in body.splitlines():
            m = re.match(r"^([A-Za-z_][\w.]*)\(", line.strip())
            inside = _inside_parentheses(line.strip()[m.end() - 1 :]) if m else None
            if inside is None:
                continue
            params = []
            for piece in split_top(inside):
                name, _, default = piece.partition("=")
                name = name.split(":")[0].strip()
                params.append((name, default.strip() if default else None))
            sigs[m.group(1)] = params
    return sigs


SIGNATURES = documented_signatures()

#: Classes the library builds for the user (documented by attribute tables, not
#: by a constructor signature) and classes whose constructor is a table
#: (Scenario) or meaningless to repeat (exceptions without their own __init__).
BUILT_BY_LIBRARY = {
    "Arm",
    "VerificationReport",
    "Distribution",
    "MuscleSet",
    "Result",
    "Scenario",
    "ArmViewer",
    "Replay",
}


def code_parameters(obj) -> list[tuple[str, object]]:
    """[(rendered name, default or inspect.Parameter.empty)] as the docs write them."""
    out = []
    sig = inspect.signature(obj)
    star = False
    for prm in sig.parameters.values():
        if prm.name in ("self", "cls"):
            continue
        if prm.kind is prm.VAR_POSITIONAL:
            out.append((f"*{prm.name}", prm.empty))
            star = True
        elif prm.kind is prm.VAR_KEYWORD:
            out.append((f"**{prm.name}", prm.empty))
        else:
            if prm.kind is prm.KEYWORD_ONLY and not star:
                out.append(("*", prm.empty))
                star = True
            out.append((prm.name, prm.default))
    return out


def public_methods(cls) -> list[str]:
    names = []
    for name, attr in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(attr, (classmethod, staticmethod)) or inspect.isfunction(attr):
            names.append(name)
    return names


def public_properties(cls) -> list[str]:
    return [n for n, a in vars(cls).items() if not n.startswith("_") and isinstance(a, property)]


def api_targets() -> dict[str, object]:
    """Every qualified name whose signature docs/api.md must document."""
    targets: dict[str, object] = {}

    def add_class(prefix: str, name: str, cls) -> None:
        if name not in BUILT_BY_LIBRARY and (
            not issubclass(cls, BaseException) or "__init__" in vars(cls)
        ):
            targets[prefix + name] = cls
        for meth in public_methods(cls):
            targets[f"{prefix}{name}.{meth}"] = getattr(cls, meth)

    for prefix, module, names in (
        ("", biarticular, biarticular.__all__),
        ("dynamics.", dynamics, dynamics.__all__),
        ("hill.", hill, hill.__all__),
        ("thelen.", thelen, thelen.__all__),
        ("viz.", viz, viz.__all__),
    ):
        for name in names:
            obj = getattr(module, name)
            if inspect.isclass(obj):
                if not (prefix == "hill." and name == "MuscleState"):
                    add_class(prefix, name, obj)
            elif inspect.isfunction(obj):
                targets[prefix + name] = obj
    for qual, obj in {
        "model.data_file": model.data_file,
        "control.default_phi": control.default_phi,
        "reproduce.reproduce": reproduce.reproduce,
        "reproduce.paper_experiment": reproduce.paper_experiment,
        "reproduce.run_as_printed": reproduce.run_as_printed,
        "cli.main": cli.main,
    }.items():
        targets[qual] = obj
    return targets


def test_every_exported_name_is_documented():
    heads = " ".join(headings(API_TEXT))
    missing = []
    for name in biarticular.__all__:
        obj = getattr(biarticular, name)
        if inspect.ismodule(obj) or inspect.isclass(obj) or inspect.isfunction(obj):
            if not re.search(rf"(?<![\w.]){re.escape(name)}\b", heads):
                missing.append(name)
        elif f"`biarticular.{name}`" not in API_TEXT:
            missing.append(name)
    assert not missing, f"names of biarticular.__all__ without a heading in docs/api.md: {missing}"


def test_every_dynamics_function_has_a_heading():
    heads = headings(API_TEXT)
    missing = [n for n in dynamics.__all__ if f"dynamics.{n}" not in heads]
    assert not missing, f"dynamics functions without a heading in docs/api.md: {missing}"


def _same(doc, code) -> bool:
    if isinstance(code, dict):
        return (
            isinstance(doc, dict)
            and doc.keys() == code.keys()
            and all(_same(doc[k], code[k]) for k in code)
        )
    if isinstance(code, (list, tuple, np.ndarray)):
        return (
            isinstance(doc, (list, tuple))
            and len(doc) == len(code)
            and all(_same(a, b) for a, b in zip(doc, code, strict=True))
        )
    if isinstance(code, bool) or code is None or isinstance(code, str):
        return doc == code and type(doc) is type(code)
    if isinstance(code, (int, float)):
        return isinstance(doc, (int, float)) and math.isclose(doc, code, rel_tol=1e-12)
    return doc == code


def _literal(text: str):
    """Evaluate a documented default: Python literals, plus ``pi``."""
    tree = ast.parse(text, mode="eval")
    allowed = (
        ast.Expression,
        ast.Constant,
        ast.List,
        ast.Tuple,
        ast.Dict,
        ast.BinOp,
        ast.UnaryOp,
        ast.Name,
        ast.Load,
        ast.Mult,
        ast.Div,
        ast.Add,
        ast.Sub,
        ast.USub,
    )
    for node in ast.walk(tree):
        if not isinstance(node, allowed) or (isinstance(node, ast.Name) and node.id != "pi"):
            raise ValueError(f"not a literal default: {text!r}")
    return eval(compile(tree, "<default>", "eval"), {"__builtins__": {}, "pi": math.pi})


def test_documented_signatures_match_the_code():
    targets = api_targets()
    assert len(targets) > 80, f"found only {len(targets)} public callables: is api_targets broken?"
    problems = []
    for qual, obj in targets.items():
        if qual not in SIGNATURES:
            problems.append(f"{qual}: no signature line in a ```text block")
            continue
        doc = SIGNATURES[qual]
        code = code_parameters(obj)
        if [n for n, _ in doc] != [n for n, _ in code]:
            problems.append(
                f"{qual}: documented ({', '.join(n for n, _ in doc)}), "
                f"code ({', '.join(n for n, _ in code)})"
            )
            continue
        for (name, doc_default), (_, code_default) in zip(doc, code, strict=True):
            if name.startswith("*"):
                continue
            if (doc_default is None) != (code_default is inspect.Parameter.empty):
                problems.append(
                    f"{qual}: parameter {name} default documented {doc_default!r}, "
                    f"code {code_default!r}"
                )
            elif doc_default is not None and not doc_default.startswith("<"):
                try:
                    value = _literal(doc_default)
                except (ValueError, SyntaxError):
                    problems.append(f"{qual}: cannot read the default of {name}: {doc_default!r}")
                    continue
                if not _same(value, code_default):
                    problems.append(
                        f"{qual}: {name}={doc_default} documented, {code_default!r} in the code"
                    )
    assert not problems, "docs/api.md vs the code:\n" + "\n".join(problems)


def test_every_documented_signature_exists():
    """The converse: no signature in docs/api.md for something that is not in the code."""
    targets = api_targets()
    extra = [q for q in SIGNATURES if q not in targets and q not in ("Scenario",)]
    unknown = []
    for qual in extra:
        head, *rest = qual.split(".")
        obj = {
            "dynamics": dynamics,
            "hill": hill,
            "thelen": thelen,
            "viz": viz,
            "model": model,
            "control": control,
            "reproduce": reproduce,
            "cli": cli,
        }.get(head)
        obj = getattr(biarticular, head, None) if obj is None else obj
        for part in rest:
            obj = getattr(obj, part, None)
        if obj is None:
            unknown.append(qual)
    assert not unknown, f"docs/api.md documents names the code does not have: {unknown}"


def test_every_public_property_is_mentioned():
    classes = {
        **{n: getattr(biarticular, n) for n in biarticular.__all__},
        **{f"viz.{n}": getattr(viz, n) for n in viz.__all__},
    }
    missing = [
        f"{name}.{prop}"
        for name, cls in classes.items()
        if inspect.isclass(cls)
        for prop in public_properties(cls)
        if f"`{prop}`" not in API_TEXT
    ]
    assert not missing, f"properties not mentioned (as `name`) in docs/api.md: {missing}"


def test_scenario_field_table_matches_the_dataclass():
    rows = table_rows(section(API_TEXT, "Scenario fields"))
    names = [code_name(r[0]) for r in rows]
    assert names == [f.name for f in dataclasses.fields(Scenario)], (
        "the Scenario field table must list every field, in the dataclass order"
    )
    default = Scenario()
    wrong = []
    for row in rows:
        name, text = code_name(row[0]), row[2].strip("`")
        if not _same(_literal(text), getattr(default, name)):
            wrong.append(f"{name}: documented {text}, Scenario() has {getattr(default, name)!r}")
    assert not wrong, "Scenario defaults in docs/api.md:\n" + "\n".join(wrong)


def test_scenario_presets_table_matches_paper_and_recommended():
    rows = table_rows(section(API_TEXT, "Scenario presets"))
    default = Scenario()
    presets = {"paper": Scenario.paper(), "recommended": Scenario.recommended()}
    documented = {code_name(r[0]): dict(zip(presets, r[1:3], strict=True)) for r in rows}
    problems = []
    for f in dataclasses.fields(Scenario):
        for key, sc in presets.items():
            differs = not _same(getattr(sc, f.name), getattr(default, f.name))
            cell = documented.get(f.name, {}).get(key, "=")
            if cell == "=":
                if differs:
                    problems.append(
                        f"Scenario.{key}().{f.name} = {getattr(sc, f.name)!r} "
                        "differs from the default but the table says '='"
                    )
            elif not _same(_literal(cell.strip("`")), getattr(sc, f.name)):
                problems.append(
                    f"Scenario.{key}().{f.name}: documented {cell}, code {getattr(sc, f.name)!r}"
                )
    assert not problems, "\n".join(problems)


@pytest.fixture(scope="module")
def short_result() -> Result:
    return biarticular.simulate(Scenario(duration=0.05), progress=False)


def test_result_table_matches_the_dataclass_and_a_real_run(short_result):
    rows = table_rows(section(API_TEXT, "Result arrays"))
    names = [code_name(r[0]) for r in rows]
    assert sorted(names) == sorted(f.name for f in dataclasses.fields(Result))
    n, k = short_result.t.shape[0], short_result.estimates.shape[1]
    checked = 0
    for row in rows:
        m = re.fullmatch(r"\(([^)]*)\)( bool)?", row[1])
        if not m:
            continue
        dims = tuple(
            {"N": n, "k": k}.get(d.strip(), None) or int(d)
            for d in m.group(1).split(",")
            if d.strip()
        )
        value = getattr(short_result, code_name(row[0]))
        assert value.shape == dims, (
            f"Result.{code_name(row[0])}: documented {row[1]}, got {value.shape}"
        )
        if m.group(2):
            assert value.dtype == bool, f"Result.{code_name(row[0])} is documented bool"
        checked += 1
    assert checked >= 15


def test_summary_keys_table_matches_a_real_summary(short_result):
    rows = table_rows(section(API_TEXT, "summary() keys"))
    assert sorted(code_name(r[0]) for r in rows) == sorted(short_result.summary())


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise AssertionError("biarticular's parser has no sub-commands")


def _long_options(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings if s.startswith("--")} - {"--help"}


def test_cli_table_lists_every_subcommand_and_option():
    subs = _subparsers(cli._build_parser())
    rows = table_rows(section(API_TEXT, "command line"))
    documented = {}
    for row in rows:
        name = code_name(row[0]).split()[1]
        documented[name] = set(re.findall(r"--[\w-]+", row[1]))
    assert set(documented) == set(subs)
    for name, sub in subs.items():
        assert documented[name] == _long_options(sub), f"biarticular {name} options"


def test_api_examples_run(monkeypatch, tmp_path):
    blocks = [b for lang, b in fences(API_TEXT) if lang == "python"]
    run = [b for b in blocks if not b.startswith(NOT_RUN)]
    assert len(run) >= 10
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__api_md__"}
    for block in run:
        exec(compile(block, str(API), "exec"), namespace)


# ---------------------------------------------------------------- all pages
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_and_images_exist(page):
    text = prose(page.read_text(encoding="utf-8"))
    targets = LINK.findall(text) + re.findall(r"<img[^>]*\ssrc=\"([^\"]+)\"", text)
    broken = []
    for target in targets:
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):
            continue  # http:, https:, mailto:
        path, _, fragment = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.exists():
            broken.append(
                f"{target} (no file {file.relative_to(ROOT) if ROOT in file.parents else file})"
            )
        elif (
            fragment
            and file.suffix == ".md"
            and fragment not in anchors(file.read_text(encoding="utf-8"))
        ):
            broken.append(f"{target} (no heading #{fragment} in {file.name})")
    assert not broken, f"{page.relative_to(ROOT)}: broken links: {broken}"


# ------------------------------------------------------------------ README
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_python_blocks_run(monkeypatch, tmp_path, capsys):
    blocks = [b for lang, b in fences(README) if lang == "python"]
    assert blocks, "README.md has no python block"
    monkeypatch.chdir(tmp_path)
    for i, block in enumerate(blocks):
        exec(compile(block, f"README.md python block {i + 1}", "exec"), {"__name__": "__readme__"})
    assert "result: PASS" in capsys.readouterr().out  # the printed verify table


def shell_commands(text: str) -> list[str]:
    """``biarticular ...`` invocations in bash blocks and inline code spans."""
    out = []
    for lang, body in fences(text):
        if lang not in ("bash", "sh", "shell", "console"):
            continue
        for line in body.splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip().removeprefix("$ ")
            for part in line.split("&&"):
                part = part.strip()
                part = re.sub(r"^python -m biarticular\b", "biarticular", part)
                if part.startswith("biarticular"):
                    out.append(part)
    out += [s for s in re.findall(r"`([^`\n]+)`", prose(text)) if s.startswith("biarticular ")]
    return out


def check_command(command: str, parser: argparse.ArgumentParser) -> str | None:
    """None if the parser accepts the documented command, else why not."""
    subs = _subparsers(parser)
    synopsis = any(c in command for c in "[]|") or re.search(r"\b[A-Z]{2,}\b", command)
    tokens = shlex.split(command.replace("[", " ").replace("]", " ").replace("|", " "))[1:]
    if not tokens:
        return None
    if tokens[0].startswith("-"):
        unknown = [
            t for t in tokens if t.startswith("--") and t not in _long_options(parser) | {"--help"}
        ]
        return f"unknown options {unknown}" if unknown else None
    sub, rest = tokens[0], tokens[1:]
    if sub not in subs:
        return f"no sub-command {sub!r} (have {sorted(subs)})"
    if synopsis:
        opts = {t.split("=")[0] for t in rest if t.startswith("--")}
        unknown = sorted(opts - _long_options(subs[sub]) - {"--help"})
        return f"biarticular {sub} has no option(s) {unknown}" if unknown else None
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            parser.parse_args([sub, *rest])
    except SystemExit as exc:
        if exc.code not in (0, None):
            return err.getvalue().strip().splitlines()[-1]
    return None


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_documented_commands_are_accepted_by_the_cli(page):
    commands = shell_commands(page.read_text(encoding="utf-8"))
    if page.name == "README.md":
        assert len(commands) >= 4, f"found only {commands} in README.md"
    bad = []
    for command in commands:
        why = check_command(command, cli._build_parser())
        if why:
            bad.append(f"{command!r}: {why}")
    assert not bad, f"{page.relative_to(ROOT)}:\n" + "\n".join(bad)


def test_readme_inline_options_exist():
    """Option fragments quoted alone in the README prose (e.g. ``--duration 2``)."""
    spans = [s for s in re.findall(r"`([^`\n]+)`", prose(README)) if s.startswith("--")]
    every = set().union(*(_long_options(p) for p in _subparsers(cli._build_parser()).values()))
    unknown = [o for s in spans for o in re.findall(r"--[\w-]+", s) if o not in every]
    assert not unknown, f"README.md quotes options no sub-command has: {unknown}"


def test_check_command_rejects_what_the_parser_rejects():
    """The command checker itself can fail: wrong options and missing arguments."""
    parser = cli._build_parser()
    assert check_command("biarticular verify --n 10 --json", parser) is None
    assert check_command("biarticular verify --bogus", parser) is not None
    assert check_command("biarticular verify [--bogus N]", parser) is not None
    assert check_command("biarticular simulate", parser) is not None  # SCENARIO missing
    assert check_command("biarticular frobnicate", parser) is not None


# ------------------------------------------------------- docs/dynamics.md verify
def test_dynamics_page_verify_table_has_the_current_rows():
    text = (ROOT / "docs" / "dynamics.md").read_text(encoding="utf-8")
    blocks = [b for _, b in fences(text) if b.lstrip().startswith("$ biarticular verify")]
    assert len(blocks) == 1, "docs/dynamics.md should quote one `$ biarticular verify` block"
    lines = blocks[0].splitlines()
    rule = next(i for i, line in enumerate(lines) if re.fullmatch(r"-+( +-+)+", line.strip()))
    spans = [m.span() for m in re.finditer(r"-+", lines[rule])]
    rows = []
    for line in lines[rule + 1 :]:
        if not line.strip():
            break
        rows.append(
            (line[spans[0][0] : spans[0][1]].strip(), line[spans[1][0] : spans[1][1]].strip())
        )
    report = biarticular.verify(biarticular.load_arm(), n=5)
    assert [r[0] for r in rows] == [c.name for c in report.checks], "row names"
    assert [r[1] for r in rows] == [c.reference for c in report.checks], "reference column"
