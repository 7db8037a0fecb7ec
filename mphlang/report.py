"""The structural report of `mph check` and `Model.explain`, in the user's terms."""

from __future__ import annotations

import math

from .compiler.flat import Variability
from .compiler.symbolic import to_modelica


def check_report(flat, structured) -> dict:
    """The facts `mph check --format json` prints (schema in the README)."""
    from .compiler.structure.explicit import solver_system

    layout = structured.layout
    closed_form = [s.symbol.name for s in solver_system(structured).explicit]
    unknowns = [v for v in flat.unknowns() if v.variability == Variability.CONTINUOUS]
    blocks = structured.blocks
    return {
        "model": flat.name,
        "equations": len(flat.equations),
        "unknowns": len(unknowns),
        "parameters": len(flat.parameters()),
        "inputs": [v.name for v in flat.inputs()],
        "aliases_eliminated": len(structured.aliases),
        "index": structured.index,
        "states": [s.name for s in layout.states],
        "algebraics": [s.name for s in layout.algebraics],
        "closed_form": closed_form,
        "differentiated": [
            {"equation": d.equation.text or to_modelica(d.equation.residual), "times": d.times,
             "origin": d.equation.origin.describe(),
             "location": str(d.equation.span) if d.equation.span else ""}
            for d in structured.differentiated
        ],
        "dummy_derivatives": [s.name for s in layout.dummy_derivatives],
        "state_sets": [{"candidates": [w.name for w, _ in spec.pairs],
                        "start_states": [w.name for q, (w, _) in enumerate(spec.pairs) if q not in spec.dummies]}
                       for spec in layout.state_sets],
        "blt": {
            "blocks": len(blocks),
            "largest": max((len(b.eqs) for b in blocks), default=0),
            "torn": [{"size": len(t.residual_eqs) + len(t.causal),
                      "tearing_vars": [_solved_name(layout, v) for v in t.tearing_vars]}
                     for t in structured.torn],
        },
        "init": {
            "fixed": _fixed_names(structured),
            "chosen": list(structured.init.chosen),
            "zero_start": list(structured.init.zero_start),
            "equations": [eq.text or to_modelica(eq.residual) for eq in structured.init.equations],
            "guessed": list(structured.init.guessed),
            "redundant": list(structured.init.redundant),
        },
    }


def _fixed_names(structured) -> list[str]:
    """Variables held at their start value: fixed states, then non-states whose `fixed = true`
    start became an initial equation (origin START)."""
    from .compiler.flat import OriginKind

    layout, problem = structured.layout, structured.init
    names = [layout.y[i].name for i in problem.fixed]
    names += [eq.text.removesuffix(" = start") for eq in problem.equations if eq.origin.kind == OriginKind.START]
    return names


def _solved_name(layout, var: int) -> str:
    return layout.solved_symbols()[var].name


def format_report(report: dict) -> str:
    """`check_report` as the text `mph check` prints."""
    lines = [
        f"model {report['model']}: {report['equations']} equations, {report['unknowns']} unknowns, "
        f"{report['parameters']} parameters ({report['aliases_eliminated']} aliases eliminated)",
        f"DAE index before reduction: {report['index']}",
        f"states ({len(report['states'])}): {_names(report['states'])}",
        f"algebraic variables: {len(report['algebraics'])} ({len(report['closed_form'])} solved in closed form, "
        f"{len(report['algebraics']) - len(report['closed_form'])} left to the solver)",
    ]
    if report["inputs"]:
        lines.append(f"inputs: {_names(report['inputs'])}")
    if report["differentiated"]:
        lines.append("differentiated equations:")
        for d in report["differentiated"]:
            where = f"  ({d['location']})" if d["location"] else ""
            lines.append(f"  {d['times']}x  {d['equation']}   [{d['origin']}]{where}")
    if report["dummy_derivatives"]:
        lines.append(f"dummy derivatives: {_names(report['dummy_derivatives'])}")
    for number, state_set in enumerate(report["state_sets"]):
        lines.append(f"state set {number + 1}: {len(state_set['start_states'])} states chosen at run time among "
                     f"{_names(state_set['candidates'])} (at the start: {_names(state_set['start_states'])})")
    blt = report["blt"]
    lines.append(f"BLT: {blt['blocks']} blocks, largest {blt['largest']}, {len(blt['torn'])} torn")
    for torn in blt["torn"]:
        lines.append(f"  torn loop of {torn['size']} equations, tearing variables {_names(torn['tearing_vars'])}")
    init = report["init"]
    lines.append(f"initialization: fixed {_names(init['fixed'])}")
    if init["chosen"]:
        lines.append(f"  fixed to their start values (under-determined otherwise): {_names(init['chosen'])}")
    if init["zero_start"]:
        lines.append(f"  warning: no start value, starting at 0: {_names(init['zero_start'])}")
    if init["equations"]:
        lines.append(f"  initial equations: {'; '.join(init['equations'])}")
    if init["redundant"]:
        lines.append(f"  warning: redundant, left out (consistent with the others): {'; '.join(init['redundant'])}")
    return "\n".join(lines)


def _names(names: list[str], limit: int = 30) -> str:
    if not names:
        return "none"
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names) - limit} more)" if len(names) > limit else "")


def explain(flat, structured, name: str) -> str:
    """What `name` is, which equation determines it, its BLT block and where it was declared."""
    variable = flat.variables.get(name)
    if variable is None and name.startswith("der(") and name.endswith(")"):
        return _explain_derivative(structured, name)
    if variable is None:
        import difflib

        close = difflib.get_close_matches(name, list(flat.variables), n=3)
        hint = f"; did you mean {', '.join(f'`{c}`' for c in close)}?" if close else ""
        return f"`{name}` is not a variable of {flat.name}{hint}"
    lines = [f"{name}: {_kind(variable, structured, name)}"]
    if variable.description:
        lines.append(f"  description: {variable.description}")
    if variable.unit:
        lines.append(f"  unit: {variable.unit}")
    if variable.span:
        lines.append(f"  declared at {variable.span} (component {variable.component or 'top level'})")
    lines += _determining(structured, name)
    alias = structured.aliases.get(name)
    if alias is not None and alias.target is not None:
        lines += _determining(structured, alias.target)
    return "\n".join(lines)


def _explain_derivative(structured, name: str) -> str:
    """`der(x)`: the derivative of a state (its y'), a dummy derivative, or absent from the system."""
    layout = structured.layout
    if any(d.name == name for d in layout.dummy_derivatives):
        kind = ("dummy derivative: an algebraic unknown of the index-1 system (Mattsson & Soederlind), "
                "because index reduction chose another state")
    elif any(d.name == name for d in layout.derivative_index):
        kind = "derivative of a state (integrated by the solver)"
    else:
        return f"`{name}` is not an unknown of the index-1 system"
    return "\n".join([f"{name}: {kind}"] + _determining(structured, name))


def _kind(variable, structured, name: str) -> str:
    if variable.variability in (Variability.PARAMETER, Variability.CONSTANT):
        return f"{variable.variability.value} = {variable.binding}"
    alias = structured.aliases.get(name)
    if alias is not None:
        return f"alias of {alias.expression()} (eliminated)"
    layout = structured.layout
    names = [s.name for s in layout.y]
    if name in names:
        i = names.index(name)
        if layout.differential[i]:
            return "state (its derivative is integrated)"
        if any(d.name == f"der({name})" for d in layout.dummy_derivatives):
            return "algebraic: its derivative is a dummy derivative (index reduction chose another state)"
        return "algebraic variable"
    if variable.top_level and variable.causality == "input":
        return "external input"
    return variable.variability.value


def _determining(structured, name: str) -> list[str]:
    layout = structured.layout
    solved = layout.solved_symbols()
    targets = {name, f"der({name})"}
    lines = []
    for number, block in enumerate(structured.blocks):
        for eq, var in zip(block.eqs, block.vars):
            if solved[var].name in targets:
                equation = structured.equations[eq]
                kind = "solved alone" if len(block.eqs) == 1 else f"in an algebraic loop of {len(block.eqs)}"
                lines.append(f"  {solved[var].name} is determined by: {equation.text or equation.residual}"
                             f"   [{equation.origin.describe()}]")
                lines.append(f"  BLT block {number + 1} of {len(structured.blocks)} ({kind})")
    return lines


class CheckReport(dict):
    """`check_report` as returned by `Model.check()`: a dict that prints as `mph check` does."""

    def __str__(self) -> str:
        return format_report(self)

    def _repr_markdown_(self) -> str:
        return "```\n" + format_report(self) + "\n```\n"


def format_matrix(name: str, matrix, rows: list[str], cols: list[str]) -> str:
    """`matrix` as a table with row and column labels; `name (r x c)` on top."""
    shape = f"{name} ({matrix.shape[0]} x {matrix.shape[1]})"
    if matrix.size == 0:
        return f"{shape}: empty"
    cells = [[f"{value + 0.0:.6g}" for value in row] for row in matrix]  # no "-0"
    head_width = max(len(r) for r in rows)
    widths = [max([len(c)] + [len(cells[i][j]) for i in range(len(rows))]) for j, c in enumerate(cols)]
    lines = [shape, " " * head_width + "  " + "  ".join(c.rjust(w) for c, w in zip(cols, widths))]
    for label, row in zip(rows, cells):
        lines.append(label.ljust(head_width) + "  " + "  ".join(v.rjust(w) for v, w in zip(row, widths)))
    return "\n".join(lines)


def format_linearization(lin) -> str:
    """The text of `mph linearize`: dx/dt = A x + B u, y = C x + D u with named rows and columns,
    then each eigenvalue λ with its natural frequency |λ| and damping ratio -Re(λ)/|λ|."""
    derivatives = [f"der({s})" for s in lin.states]
    parts = [
        f"linearization at t = {lin.t:g}:  der(x) = A x + B u,  y = C x + D u",
        f"x (states):  {', '.join(lin.states) or 'none'}",
        f"u (inputs):  {', '.join(lin.inputs) or 'none'}",
        f"y (outputs): {', '.join(lin.outputs) or 'none'}",
        "",
        format_matrix("A", lin.A, derivatives, list(lin.states)),
        format_matrix("B", lin.B, derivatives, list(lin.inputs)),
        format_matrix("C", lin.C, list(lin.outputs), list(lin.states)),
        format_matrix("D", lin.D, list(lin.outputs), list(lin.inputs)),
        "",
    ]
    modes = lin.modes()
    if not modes:
        return "\n".join(parts + ["eigenvalues: none (no states)"])
    rows = [("eigenvalue", "wn [rad/s]", "zeta", "f [Hz]")]
    for value, wn, zeta in modes:
        text = f"{value.real:.6g}" + (f" {'+' if value.imag >= 0 else '-'} {abs(value.imag):.6g}j"
                                      if value.imag else "")
        rows.append((text, f"{wn:.6g}", f"{zeta:.4g}", f"{wn / (2 * math.pi):.6g}"))
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    parts.append("eigenvalues:")
    parts += ["  " + "  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join(parts)
