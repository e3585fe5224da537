"""The state machine as a diagram for the live view: laid out once by Graphviz
(``dot``, the graph layout tool made for this), the active states coloured by a style
sheet that changes as the machine runs (the drawing itself never changes)."""

from __future__ import annotations

import html
import re
import shutil
import subprocess
from collections.abc import Iterator

from rapidbaxter.tasks import Concurrence, Reserving, State, StateMachine

ACTIVE = "#f59f00"
"""Fill of a state that runs now."""


def machines(machine: StateMachine, prefix: str = "") -> Iterator[tuple[StateMachine, str]]:
    """The machine and every machine nested in it, each with its node-id prefix (the
    same ids as :meth:`StateMachine.to_mermaid`)."""
    yield machine, prefix
    for name, state in machine.states.items():
        yield from _inner(state, f"{prefix}{name}")


def _inner(state: State, node: str) -> Iterator[tuple[StateMachine, str]]:
    if isinstance(state, Reserving):
        yield from _inner(state.child, node)
    elif isinstance(state, StateMachine):
        yield from machines(state, f"{node}__")
    elif isinstance(state, Concurrence):
        for child, sub in state.children.items():
            yield from _inner(sub, f"{node}__{child}")


def active_nodes(machine: StateMachine) -> list[str]:
    """Node ids of the states running now (one per running machine)."""
    return [f"{prefix}{m.current}" for m, prefix in machines(machine) if m.current is not None]


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_dot(machine: StateMachine) -> str:
    """The machine in Graphviz's DOT language: nested machines and concurrent regions
    as clusters, final outcomes as double circles."""
    lines = [
        "digraph machine {",
        '  graph [rankdir=TB, fontname="Helvetica", fontsize=11, bgcolor="transparent"];',
        '  node [shape=box, style="rounded,filled", fillcolor="#e9ecef", fontname="Helvetica",'
        " fontsize=11];",
        '  edge [fontname="Helvetica", fontsize=9, color="#868e96"];',
    ]
    lines += _body(machine, "", "  ")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _entry(state: State, node: str) -> str:
    """The node an edge into ``state`` points at (a cluster has no node of its own)."""
    if isinstance(state, Reserving):
        return _entry(state.child, node)
    if isinstance(state, StateMachine):
        return _entry(state.states[state.initial], f"{node}__{state.initial}")
    if isinstance(state, Concurrence):
        child, sub = next(iter(state.children.items()))
        return _entry(sub, f"{node}__{child}")
    return node


def _body(machine: StateMachine, prefix: str, indent: str) -> list[str]:
    out: list[str] = []
    for name, state in machine.states.items():
        out += _state(name, state, f"{prefix}{name}", indent)
    for outcome in machine.outcomes:
        node = f"{prefix}end_{outcome}"
        out.append(f"{indent}{_quote(node)} [id={_quote('n_' + node)}, label={_quote(outcome)},"
                   ' shape=doublecircle, fillcolor="#dee2e6", fontsize=9];')  # fmt: skip
    for name, table in machine.transitions.items():
        source = _entry(machine.states[name], f"{prefix}{name}")  # a cluster: its first node
        for outcome, target in table.items():
            dest = (f"{prefix}end_{target}" if target in machine.outcomes
                    else _entry(machine.states[target], f"{prefix}{target}"))  # fmt: skip
            out.append(f"{indent}{_quote(source)} -> {_quote(dest)} [label={_quote(outcome)}];")
    return out


def _state(name: str, state: State, node: str, indent: str) -> list[str]:
    if isinstance(state, Reserving):
        return _state(name, state.child, node, indent)
    if isinstance(state, StateMachine | Concurrence):
        out = [f"{indent}subgraph {_quote('cluster_' + node)} {{",
               f"{indent}  label={_quote(name)}; style=rounded; color=\"#adb5bd\";"]  # fmt: skip
        if isinstance(state, StateMachine):
            out += _body(state, f"{node}__", indent + "  ")
        else:
            for child, sub in state.children.items():
                out += _state(child, sub, f"{node}__{child}", indent + "  ")
        out.append(f"{indent}}}")
        return out
    return [f"{indent}{_quote(node)} [id={_quote('n_' + node)}, label={_quote(name)}];"]


class Diagram:
    """A machine's diagram (its DOT, from :func:`to_dot`) drawn once as SVG; :meth:`html`
    colours the states given as running."""

    def __init__(self, dot: str) -> None:
        self.dot = dot
        self.svg = _render(dot)
        self._labels = dict(re.findall(r'"([^"]+)" \[id="n_[^"]+", label="([^"]*)"', dot))

    def html(self, active: list[str]) -> str:
        """The diagram with the states ``active`` (node ids) coloured (or, without
        Graphviz, the running states listed)."""
        if self.svg is None:
            running = ", ".join(html.escape(self._labels.get(a, a)) for a in active) or "—"
            return (
                "<p><i>Install Graphviz (<code>dot</code>) to see the diagram.</i></p>"
                f"<p>running: <b>{running}</b></p>"
            )
        css = "".join(
            f"#{_css_id('n_' + node)} > path, #{_css_id('n_' + node)} > polygon {{fill: {ACTIVE};}}"
            for node in active
        )
        return f"<div style='width:100%'><style>{css}</style>{self.svg}</div>"


def _css_id(text: str) -> str:
    return re.sub(r"([^A-Za-z0-9_-])", r"\\\1", text)


def _render(dot: str) -> str | None:
    """SVG of ``dot`` sized to its panel (None when Graphviz is not installed)."""
    exe = shutil.which("dot")
    if exe is None:
        return None
    svg = subprocess.run(
        [exe, "-Tsvg"], input=dot, capture_output=True, text=True, check=True, timeout=30
    ).stdout
    svg = svg[svg.index("<svg") :]
    # Fit the panel's width: drop the fixed size, keep the viewBox.
    return re.sub(r'<svg width="[^"]*" height="[^"]*"', '<svg style="width:100%;height:auto"', svg)
