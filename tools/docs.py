"""The generated parts of ``docs/``: parameter tables, ``dualfuel`` options, case-file signals.

Each executable's node is built in a private rclpy context (no parameter overrides) and its
declared parameters are read back: name, type, default, range and description, the unit being
the ``[unit]`` suffix that :func:`dualfuel_ros.nodes.common.float_param` appends to a
description. The ``dualfuel`` subcommands and their options come from
:func:`dualfuel_ros.cli.build_parser`, the case file's signals from
:data:`dualfuel_ros.cases.SIGNALS`, the built-in controllers from the registry
(:mod:`dualfuel_ros.control.registry`; plug-ins are left out, so that an installed one does not
make the documents stale). A document keeps its hand-written text; only the parts
between ``<!-- BEGIN GENERATED: key -->`` and ``<!-- END GENERATED: key -->`` are rewritten::

    python -m tools.docs            # rewrite the generated sections
    python -m tools.docs --check    # exit status 1 if one is out of date

``test/test_docs.py`` runs the check, so the documents cannot drift from the code.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import math
import re
import sys
from importlib.metadata import distribution
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"
"""The folder of the documents whose generated sections this module writes."""

SECTION = re.compile(r"(<!-- BEGIN GENERATED: (?P<key>[\w-]+) -->\n)(?P<body>.*?)"
                     r"(<!-- END GENERATED: (?P=key) -->)", re.S)

TOPIC = re.compile(r"(?<![\w`])(/[\w<>*{}/.-]*[\w>*}])")
"""A topic name in a description (shown as code, so that ``<name>`` is not read as HTML)."""

TYPE_NAMES = {1: "bool", 2: "integer", 3: "double", 4: "string"}
"""rcl_interfaces ParameterType codes of the types the nodes declare."""


def executables() -> dict[str, str]:
    """Return the node executables of the installed package: name -> ``module:function``."""
    eps = distribution("dualfuel_ros").entry_points
    return {ep.name: ep.value for ep in sorted(eps, key=lambda e: e.name)
            if ep.group == "console_scripts" and ep.value.startswith("dualfuel_ros.nodes.")}


def node_class(target: str):
    """Return the rclpy Node subclass defined in the module of entry point ``module:function``."""
    from rclpy.node import Node
    module = importlib.import_module(target.split(":")[0])
    classes = [c for c in vars(module).values() if inspect.isclass(c) and issubclass(c, Node)
               and c.__module__ == module.__name__]
    if len(classes) != 1:
        raise RuntimeError(f"{module.__name__} defines {len(classes)} Node classes, expected 1")
    return classes[0]


def _number(value) -> str:
    """Format a parameter value or range bound as the document shows it."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        if math.isinf(value):
            return "-inf" if value < 0 else "inf"
        text = f"{value:.10g}"
        return text if "e" not in text else f"{value:.6g}"
    return str(value)


def _coefficient_source(names_values: dict) -> dict:
    """Find the file of ``config/params/`` that holds a node's model-coefficient defaults.

    Returns name -> that file for each coefficient parameter when all their values equal the
    file's (so that the document names the file rather than copying its numbers), else {}.
    """
    from dualfuel_ros.model.coefficients import PARAMETER_NAMES, load_coefficients
    from dualfuel_ros.resources import config_path
    if not all(n in names_values for n in PARAMETER_NAMES):
        return {}
    for path in sorted(Path(config_path("params")).glob("*.yaml")):
        try:
            coeffs = load_coefficients(path)
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if all(math.isclose(getattr(coeffs, n), names_values[n], rel_tol=0.0, abs_tol=0.0)
               for n in PARAMETER_NAMES):
            return {n: f"`config/params/{path.name}`" for n in PARAMETER_NAMES}
    return {}


def parameter_rows(cls) -> list[dict]:
    """Read back the parameters the node class ``cls`` declares, in declaration order.

    Those every rclpy node has (``use_sim_time`` …) are left out. A class's ``DOCS_PARAMETERS``
    (name -> value) are given to build it, and shown as required. Returns dicts of name, type,
    default, range, unit, description and read_only.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    ctx = Context()
    rclpy.init(args=[], context=ctx)
    try:
        bare = Node("dualfuel_docs_bare", context=ctx, start_parameter_services=False,
                    enable_rosout=False)
        builtin = set(bare.list_parameters([], 0).names)
        bare.destroy_node()
        overrides = getattr(cls, "DOCS_PARAMETERS", {})
        node = cls(context=ctx, start_parameter_services=False, enable_rosout=False,
                   parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        try:
            names = [n for n in node.list_parameters([], 0).names if n not in builtin]
            descriptors = node.describe_parameters(names)
            values = {n: p.value for n, p in zip(names, node.get_parameters(names))}
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    sources = _coefficient_source(values)
    rows = []
    for name, d in zip(names, descriptors):
        text = d.description
        unit = ""
        m = re.search(r" \[([^\],]+)\]$", text)  # a unit has no comma; "[0, x_max]" is text
        if m:
            unit, text = m.group(1), text[:m.start()]
        if d.floating_point_range:
            r = d.floating_point_range[0]
            span = f"{_number(r.from_value)} … {_number(r.to_value)}"
        elif d.integer_range:
            r = d.integer_range[0]
            span = f"{_number(r.from_value)} … {_number(r.to_value)}"
        else:
            m = re.search(r" \(one of: ([^)]+)\)$", text)
            span = " \\| ".join(f"`{c}`" for c in m.group(1).split(", ")) if m else ""
            if m:
                text = text[:m.start()]
        value = values[name]
        default = sources.get(name) or (f"`{value}`" if isinstance(value, str) else _number(value))
        if name in overrides:
            default = "required"
        rows.append({"name": name, "type": TYPE_NAMES.get(d.type, str(d.type)), "default": default,
                     "range": span or "–", "unit": unit or "–", "description": text,
                     "read_only": d.read_only})
    return rows


def _md(text: str) -> str:
    """``text`` for Markdown: ``<``/``>`` outside code spans escaped, so ``<name>`` shows."""
    parts = str(text).split("`")
    for i in range(0, len(parts), 2):
        parts[i] = parts[i].replace("<", "&lt;").replace(">", "&gt;")
    return "`".join(parts)


def _cell(text: str) -> str:
    """``text`` for a Markdown table cell."""
    return _md(" ".join(str(text).split())).replace("|", "\\|")


def parameters_markdown(name: str, cls) -> str:
    """Render the parameter table of one executable."""
    lines = [f"### `{name}`", "",
             "| parameter | type | default | range | unit | description |",
             "|---|---|---|---|---|---|"]
    for r in parameter_rows(cls):
        desc = _cell(TOPIC.sub(r"`\1`", r["description"]))
        lines.append(f"| `{r['name']}` | {r['type']} | {r['default']} | {r['range']} | "
                     f"{r['unit']} | "
                     f"{desc}{'' if r['read_only'] else ' (settable at run time)'} |")
    return "\n".join(lines)


def all_parameters_markdown() -> str:
    """Render the parameter tables of every node executable."""
    return "\n\n".join(parameters_markdown(name, node_class(target))
                       for name, target in executables().items())


def _option(action) -> str:
    """Format an argparse argument as the document shows it: ``--out DIR``, ``TOPICS …``."""
    if not action.option_strings:
        more = " …" if action.nargs in ("*", "+") else ""
        return f"`{action.metavar or action.dest.upper()}`{more}"
    if action.nargs == 0:
        return ", ".join(f"`{o}`" for o in action.option_strings)
    metavar = action.metavar or (action.dest.upper() if not action.choices else
                                 "{" + ",".join(action.choices) + "}")
    return ", ".join(f"`{o} {metavar}`" for o in action.option_strings)


def commands_markdown() -> str:
    """Render every ``dualfuel`` subcommand: its usage, description and options."""
    from dualfuel_ros.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    out = []
    for cmd, p in sub.choices.items():
        usage = " ".join(p.format_usage().split())[len("usage: "):]
        out += [f"### `dualfuel {cmd}`", "", _cell(helps.get(cmd) or "") + ".", "", "```", usage,
                "```", ""]
        if p.description:
            out += [_md(" ".join(p.description.split())), ""]
        out += ["| argument | default | meaning |", "|---|---|---|"]
        for a in p._actions:
            if isinstance(a, argparse._HelpAction):
                continue
            if a.nargs == 0:
                default = "off"
            elif a.default is None or not a.option_strings:
                default = "–"
            else:
                default = f"`{a.default}`"
            out.append(f"| {_option(a)} | {default} | {_cell(a.help or '')} |")
        out.append("")
    return "\n".join(out).rstrip()


def signals_markdown() -> str:
    """Render the case file's scheduled signals with their ranges (``cases.SIGNALS``)."""
    from dualfuel_ros.cases import SIGNALS
    lines = ["| signal | unit | range | meaning |", "|---|---|---|---|"]
    for name, (lo, hi, unit, meaning) in SIGNALS.items():
        span = f"{_number(round(lo, 9))} … {_number(round(hi, 9))}"
        lines.append(f"| `{name}` | {unit or '–'} | {span} | {_cell(meaning)} |")
    return "\n".join(lines)


def controllers_markdown() -> str:
    """Render the built-in controllers' registry descriptors (``control.registry``)."""
    from dualfuel_ros.control import registry
    lines = ["| controller | node (executable) | topics | needs beside it | closes the loop "
             "| meaning |", "|---|---|---|---|---|---|"]
    for c in registry.controllers(registry.builtin_names()):
        topics = [f"`/{c.topic()}` (SOI)"] + [
            f"`/{c.topic(t.name)}` (trace `{c.trace_key(t)}`: {t.description})"
            for t in c.traces]
        needs = ", ".join(f"`{n}`" for n in c.needs) or "–"
        lines.append(f"| `{c.name}` | `{c.node_name}` | {_cell('; '.join(topics))} | {needs} | "
                     f"{'yes' if c.feedback else 'no'} | {_cell(c.description)} |")
    return "\n".join(lines)


GENERATORS = {
    "executables.md": {"parameters": all_parameters_markdown, "commands": commands_markdown},
    "case_files.md": {"signals": signals_markdown},
    "controllers.md": {"controllers": controllers_markdown},
}
"""Generated sections: document (in ``docs/``) -> {section key -> function returning Markdown}."""


def update(text: str, document: str) -> str:
    """``text`` of ``docs/<document>`` with every generated section rewritten from the code."""
    generators = GENERATORS[document]
    seen = {m.group("key") for m in SECTION.finditer(text)}
    missing = sorted(set(generators) - seen)
    if missing:
        raise ValueError(f"{document} has no generated section {missing[0]!r}")
    unknown = sorted(seen - set(generators))
    if unknown:
        raise ValueError(f"{document}: no generator for section {unknown[0]!r}")
    rendered = {key: generators[key]() for key in seen}
    return SECTION.sub(lambda m: m.group(1) + rendered[m.group("key")] + "\n" + m.group(4), text)


def stale(folder: Path = DOCS) -> list[str]:
    """List the documents in ``folder`` whose generated sections differ from the code."""
    return [name for name in GENERATORS
            if update((folder / name).read_text(), name) != (folder / name).read_text()]


def main(argv=None) -> int:
    """Rewrite the generated sections of ``docs/`` (or, with ``--check``, list stale ones)."""
    ap = argparse.ArgumentParser(prog="python -m tools.docs",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true",
                    help="exit status 1 if a document is out of date")
    ap.add_argument("--docs", type=Path, default=DOCS, help=f"documents folder (default {DOCS})")
    args = ap.parse_args(argv)
    if args.check:
        names = stale(args.docs)
        for name in names:
            print(f"{args.docs / name} is out of date: run "
                  "python -m tools.docs", file=sys.stderr)
        return 1 if names else 0
    for name in GENERATORS:
        path = args.docs / name
        text = path.read_text()
        new = update(text, name)
        if new != text:
            path.write_text(new)
            print(f"rewrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
