"""Markdown generated from the package and from the result JSONs (one source per number).

Used by ``docs/_scripts/gen_pages.py`` (the mkdocs-gen-files step of ``mkdocs build``)
and by ``docs/_scripts/sync_readme.py`` (the README's generated blocks, checked by
``tests/test_docs_sync.py``). Reads the installed or checked-out ``catomenv`` and the JSON
files under ``docs/``; imports no Numba kernel, compiles nothing, needs no network.

A result page is one row of :data:`RESULTS` (its page, title, JSON files and renderer):
a new benchmark JSON needs one line there; without a renderer of its own it gets
:func:`render_generic` (provenance, scalars, and a table per list of records).
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import math
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
NOT_RECORDED = "not recorded"

# --------------------------------------------------------------------------- helpers


def load(rel: str) -> dict:
    """The JSON ``docs/<rel>``."""
    return json.loads((DOCS / rel).read_text())


def fmt(v, digits: int = 3) -> str:
    """A number with ``digits`` significant figures ('—' for None/NaN)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        t = f"{v:.{digits}g}"
        if "e" in t:  # 1.37e+06 -> 1.37e6, 1e-05 -> 1e-5
            m, e = t.split("e")
            t = f"{m}e{int(e)}"
        return t
    return str(v)


def table(header: list[str], rows: list[list]) -> str:
    """A Markdown table (cells formatted with :func:`fmt`, pipes escaped)."""

    def cell(x):
        return fmt(x).replace("|", "\\|")

    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _find(d, keys: tuple[str, ...]):
    """The first value of any of ``keys`` in ``d`` or in its ``meta``/``machine`` dicts."""
    if not isinstance(d, dict):
        return None
    for k in keys:
        if k in d:
            return d[k]
    for sub in ("meta", "machine"):
        if isinstance(d.get(sub), dict):
            v = _find(d[sub], keys)
            if v is not None:
                return v
    return None


def provenance(d: dict, rel: str) -> str:
    """What the JSON says about the run that wrote it: machine, date, commit, command.

    Anything the JSON does not hold is said to be not recorded (never guessed). The run
    notes of ``docs/bench/runs.yaml`` (the command, and the date and commit written down
    when the run was committed) are quoted as such.
    """
    machine = _find(d, ("machine",))
    if isinstance(machine, dict):
        parts = [
            f"{k} {fmt(v) if not isinstance(v, list) else ', '.join(fmt(x) for x in v)}"
            for k, v in machine.items()
        ]
        machine = "; ".join(parts)
    load_avg = _find(d, ("load_avg", "load_start", "load"))
    if isinstance(load_avg, list):
        load_avg = ", ".join(fmt(x) for x in load_avg)
    date = _find(d, ("created", "date", "timestamp"))
    commit = _find(d, ("commit", "git_commit"))
    command = _find(d, ("command",))
    note = run_notes().get(rel, {})
    lines = [
        f"* JSON: `docs/{rel}`",
        f"* machine: {machine or NOT_RECORDED}"
        + (f" (load average at the start: {load_avg})" if load_avg is not None else ""),
        f"* date: {date or NOT_RECORDED}"
        + (f" (run notes: {note['date']})" if not date and note.get("date") else ""),
        f"* commit: {commit or NOT_RECORDED}"
        + (f" (run notes: {note['commit']})" if not commit and note.get("commit") else ""),
    ]
    cmd = command or note.get("command")
    if cmd:
        lines.append(f"* command: `{cmd}`")
    if note.get("machine") and not machine:
        lines.append(f"* run notes on the machine: {note['machine']}")
    return "\n".join(lines) + "\n"


def provenance_table(rels: list[str]) -> str:
    """One row per JSON: date, commit, machine and command (JSON first, then run notes)."""
    rows = []
    for rel in rels:
        d, note = load(rel), run_notes().get(rel, {})
        date = _find(d, ("created", "date", "timestamp")) or note.get("date") or NOT_RECORDED
        commit = _find(d, ("commit", "git_commit")) or note.get("commit") or NOT_RECORDED
        machine = note.get("machine") or NOT_RECORDED
        cmd = _find(d, ("command",)) or note.get("command")
        rows.append([f"`{rel}`", date, commit, machine, f"`{cmd}`" if cmd else NOT_RECORDED])
    return table(["JSON", "date", "commit", "machine", "command"], rows) + (
        "\n(The JSONs of these runs do not record date, commit or machine: the values are "
        "the run notes of `docs/bench/runs.yaml`.)\n"
    )


_RUN_NOTES: dict | None = None


def run_notes() -> dict:
    """``docs/bench/runs.yaml``: per JSON file, the command and the run's recorded context."""
    global _RUN_NOTES
    if _RUN_NOTES is None:
        import yaml

        p = DOCS / "bench" / "runs.yaml"
        _RUN_NOTES = (yaml.safe_load(p.read_text()) or {}) if p.exists() else {}
    return _RUN_NOTES


def rst_to_md(text: str) -> str:
    """A catomenv docstring (Markdown with reST inline markup) as plain Markdown."""
    text = inspect.cleandoc(text)
    text = re.sub(r":(?:mod|class|func|data|attr|meth|obj|exc):`~?([^`]+)`", r"`\1`", text)
    text = re.sub(r"``([^`]+)``", r"`\1`", text)
    out = []
    for line in text.splitlines():
        s = line.strip()
        if re.fullmatch(r"\|[-:| ]+\|", s):
            line = s  # a table's separator row
        elif s.startswith("|") and s.endswith("|") and len(s) > 1:
            # cells are separated by " | "; a bare "|" inside a cell (|Fs|) is escaped
            cells = [c.strip() for c in s[1:-1].split(" | ")]
            line = "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"
        out.append(line.rstrip())
    return "\n".join(out).strip() + "\n"


# -------------------------------------------------------------------------- the envs

#: the environments: id (or entry), scene, what the page is called
ENV_PAGES = [
    ("catomenv/SquareActuator-v1", "square", "square-actuator"),
    ("catomenv/PumpActuator-v1", "pump", "pump-actuator"),
    ("catomenv/PrimitiveMI-v1", "primitive", "primitive-mi"),
]
PARALLEL_PAGE = "parallel"
FIDELITIES = ("analytic", "rigid-frames", "elastic")
#: the env rows of docs/bench/env-dem-vector.json for each scene (its bench scene name)
BENCH_SCENE = {"square": "square-4x1", "pump": "pump-4"}


def env_class(env_id: str):
    from catomenv.envs.registration import ENV_IDS

    mod, name = ENV_IDS[env_id][1].split(":")
    return getattr(importlib.import_module(mod), name)


def env_sizes(scene: str) -> tuple[int, int, int, str]:
    """(n_active, observation size, action size, the default scene) at the default kwargs."""
    from catomenv.defaults import BACKEND_SCENE
    from catomenv.envs.spec import n_obs
    from catomenv.fidelity.analytic_backend import scene_params

    p = scene_params(scene, {})
    n = int(p["amax"].shape[0]) if "amax" in p else int(p["Nz"])
    keys = {"square": ("Nz", "Nx", "window"), "pump": ("Nz", "n_cycles"),
            "primitive": ("n_reattach",)}[scene]  # fmt: skip
    desc = ", ".join(f"{k} = {BACKEND_SCENE[scene][k].default}" for k in keys)
    return n, n_obs(n), 2 * n, desc


def sci(x: float) -> str:
    """``x`` with two significant figures, as 73, 1.2e5 (no "+" or leading zeros)."""
    if x < 1e4:
        return f"{x:.2g}" if x < 100 else f"{x:.0f}"
    m, e = f"{x:.1e}".split("e")
    return f"{m}e{int(e)}"


def _label(bench_scene: str) -> str:
    """The bench's scene name as text: pump-4 -> pump Nz = 4, square-8x2 -> square 8×2."""
    kind, _, size = bench_scene.partition("-")
    if kind == "pump" and size:
        return f"pump Nz = {size}"
    return f"{kind} {size.replace('x', '×')}".strip()


def dem_steps_per_s(scene: str) -> str:
    """Single-env steps/s of the DEM fidelities (quasi-static), relax → implicit solver, from
    env-dem-solver.json (both solvers in one run)."""
    bs = BENCH_SCENE.get(scene)
    if bs is None:
        return NOT_RECORDED
    rows = {(r["fidelity"], r.get("solver") or "relax"): r
            for r in load("bench/env-dem-solver.json")["rows"]
            if r["scene"] == bs and r["time_mode"] == "quasi_static"}  # fmt: skip
    if not rows:
        return NOT_RECORDED

    def one(f, sv):
        r = rows.get((f, sv))
        return sci(r["single_steps_per_s"]) if r and r["single_steps_per_s"] else "—"

    vals = [f"{one(f, 'relax')} → {one(f, 'implicit')}" for f in ("rigid-frames", "elastic")]
    return " / ".join(vals) + f" ({_label(bs)})"


def analytic_steps_per_s(scene: str) -> str:
    """Single and vector env steps/s of the analytic fidelity from env-analytic.json."""
    p = DOCS / "bench" / "env-analytic.json"
    if not p.exists():
        return NOT_RECORDED
    rows = [
        r
        for r in json.loads(p.read_text()).get("rows", [])
        if r.get("fidelity") == "analytic" and r.get("scene", "").startswith(scene)
    ]
    if not rows:
        return NOT_RECORDED
    r = rows[0]
    vec = sci(r["vector_steps_per_s"]) if r.get("vector_steps_per_s") else "—"
    return (
        f"{sci(r['single_steps_per_s'])} / {vec} ({_label(r['scene'])}, {r.get('num_envs')} copies)"
    )


def env_table(site: bool = True) -> str:
    """The table of the environments: in the site (links to the env pages) or in the
    README (links to the env classes' source files, whose docstrings the pages show)."""
    from catomenv.envs.parallel import N_LOCAL
    from catomenv.envs.registration import ENV_IDS

    rows = []
    for env_id, scene, page in ENV_PAGES:
        n, no, na, desc = env_sizes(scene)
        link = f"{page}.md" if site else ENV_IDS[env_id][1].split(":")[0].replace(".", "/") + ".py"
        rows.append(
            [
                f"[`{env_id}`]({link})",
                desc,
                f"{n}",
                f"{no}",
                f"{na}",
                analytic_steps_per_s(scene),
                dem_steps_per_s(scene),
            ]
        )
    link = f"{PARALLEL_PAGE}.md" if site else "catomenv/envs/parallel.py"
    rows.append(
        [
            f"[`catomenv.parallel_env(scene=...)`]({link})",
            "any of the above",
            "one agent each",
            f"{N_LOCAL} per agent",
            "2 per agent",
            "—",
            "—",
        ]
    )
    header = [
        "id",
        "default scene",
        "active modules",
        "observation",
        "action",
        "analytic steps/s: single / vector env",
        "DEM steps/s, relax → implicit: rigid-frames / elastic",
    ]
    return table(header, rows) + (
        "\nEvery env takes `fidelity=` "
        + " | ".join(f'`"{f}"`' for f in FIDELITIES)
        + ' (default `"analytic"`). DEM steps/s: the single env, quasi-static time mode '
        "(one loading increment per step, the paper's rule), on the bench scene named in "
        'brackets, with `solver="relax"` (default) → `solver="implicit"`.\n'
    )


def env_page(env_id: str, scene: str) -> str:
    cls = env_class(env_id)
    n, no, na, desc = env_sizes(scene)
    doc = rst_to_md(cls.__doc__)
    summary, _, rest = doc.partition("\n\n")
    head = [
        f"# {env_id}",
        "",
        summary.replace("\n", " "),
        "",
        "```python",
        "import gymnasium as gym",
        "import catomenv  # registers the ids",
        "",
        f'env = gym.make("{env_id}")  # fidelity="analytic" by default',
        "```",
        "",
        table(
            ["class", "default scene", "active modules", "observation", "action"],
            [
                [
                    f"`{cls.__module__}.{cls.__name__}`",
                    desc,
                    n,
                    f"Box(-1, 1, ({no},))",
                    f"Box(-1, 1, ({na},))",
                ]
            ],
        ),
        "Generated from the class docstring (`help(env.unwrapped)` shows the same text).",
        "",
    ]
    return "\n".join(head) + "\n" + rest


def parallel_page() -> str:
    import catomenv
    from catomenv.envs import parallel

    return "\n".join(
        [
            "# PettingZoo parallel env",
            "",
            "```python",
            "import catomenv",
            "",
            'env = catomenv.parallel_env(scene="pump", Nz=6)',
            "observations, infos = env.reset(seed=0)",
            "actions = {a: env.action_space(a).sample() for a in env.agents}",
            "observations, rewards, terminations, truncations, infos = env.step(actions)",
            "```",
            "",
            "`catomenv.parallel_env`: " + rst_to_md(catomenv.parallel_env.__doc__),
            rst_to_md(parallel.__doc__),
            "Every other argument, the observation features and the reward are those of the "
            "Gymnasium env of the scene: [square](square-actuator.md), [pump](pump-actuator.md), "
            "[primitive M-I](primitive-mi.md).",
            "",
        ]
    )


# ------------------------------------------------------------------------- reference


def cli_page() -> str:
    """`catomenv --help` and every sub-command's and benchmark's help, from argparse."""
    os.environ["COLUMNS"] = "100"
    from catomenv import cli
    from catomenv.commands import bench

    out = ["# Command line", "",
           "Generated from the argparse parsers of `catomenv/cli.py` and "
           "`catomenv/commands/` (`catomenv COMMAND --help` prints the same).", "",
           "```text", cli._parser().format_help().rstrip(), "```", ""]  # fmt: skip
    for name, help_ in cli.COMMANDS.items():
        m = importlib.import_module(f"catomenv.commands.{name}")
        p = argparse.ArgumentParser(prog=f"catomenv {name}", description=help_)
        m.add_arguments(p)
        out += [f"## catomenv {name}", "", "```text", p.format_help().rstrip(), "```", ""]
    out += ["## Benchmarks", "", "`catomenv bench NAME [options]`; each prints a table and "
            "writes JSON.", ""]  # fmt: skip
    for name, mod in sorted(bench.available().items()):
        m = importlib.import_module(mod)
        p = argparse.ArgumentParser(prog=f"catomenv bench {name}", description=m.TITLE)
        m.add_arguments(p)
        out += [f"### catomenv bench {name}", "", "```text", p.format_help().rstrip(), "```", ""]
    return "\n".join(out)


#: the tables of catomenv.defaults and where they are used
CONFIG_TABLES = [
    ("MODULE", "config section `module` (and the builders' and backends' kwargs)"),
    ("ACTUATION", "config section `actuation`"),
    ("SCENE", "config section `scene`"),
    ("DEM", "config section `dem`"),
    ("PROGRAM", "config section `program` (the quasi-static loading program, Sec. 4.1)"),
    (
        "REFINEMENT",
        "refinement levels of the self-checking program (`catomenv.measure.adaptive.Refinement`)",
    ),
    ("DIAGNOSTICS", "thresholds of the per-point diagnostics"),
    ("ENV", "environment options (`gym.make(id, **options)`)"),
]


def _param_comments() -> dict[tuple[str, str], str]:
    """The comment lines above each ``"key": ...`` row of the tables in defaults.py."""
    import catomenv.defaults as D

    src = Path(D.__file__).read_text().splitlines()
    out, table_name, pending = {}, None, []
    for line in src:
        m = re.match(r"^([A-Z_]+) = \{", line)
        if m:
            table_name, pending = m.group(1), []
            continue
        if table_name is None:
            continue
        if line.startswith("}"):
            table_name = None
            continue
        s = line.strip()
        if s.startswith("#"):
            pending.append(s.lstrip("#").strip())
            continue
        km = re.match(r'^"([A-Za-z_0-9]+)":', s)
        if km:
            out[(table_name, km.group(1))] = " ".join(pending)
            pending = []
    return out


def _range(p) -> str:
    if p.kind == "choice":
        return " \\| ".join(f"`{c}`" for c in p.choices)
    if p.kind == "bool":
        return "true \\| false"
    lo = "−∞" if p.lo is None else fmt(p.lo, 6)
    hi = "∞" if p.hi is None else fmt(p.hi, 6)
    left = "(" if (p.lo_open or p.lo is None) else "["
    right = ")" if (p.hi_open or p.hi is None) else "]"
    kind = " integer" if p.kind == "int" else ""
    return f"{left}{lo}, {hi}{right}{kind}"


def config_page() -> str:
    """Every key of the Param tables of catomenv.defaults: default, range, unit, meaning."""
    import catomenv.defaults as D

    comments = _param_comments()
    out = ["# Configuration keys", "",
           "Generated from the `Param` rows of `catomenv/defaults.py`, the one home of every "
           "numerical default and range check (SI units). A value outside its range is "
           "refused with a `ConfigError` naming the key and the range.", ""]  # fmt: skip
    for name, where in CONFIG_TABLES:
        tab = getattr(D, name)
        out += [f"## `{name}`", "", f"Used for: {where}.", ""]
        rows = []
        for key, p in tab.items():
            rows.append(
                [
                    f"`{key}`",
                    "None" if p.default is None else fmt(p.default, 6),
                    _range(p),
                    p.unit or "–",
                    comments.get((name, key), ""),
                ]
            )
        out.append(table(["key", "default", "allowed", "unit", "meaning"], rows))
    out += [
        "## Backends' scene kwargs (`BACKEND_SCENE`)",
        "",
        "The scene keyword arguments of every env fidelity (`gym.make(id, **kwargs)`).",
        "",
    ]
    for scene, tab in D.BACKEND_SCENE.items():
        rows = [[f"`{k}`", fmt(p.default, 6), _range(p), p.unit or "–"] for k, p in tab.items()]
        out += [f"### {scene}", "", table(["key", "default", "allowed", "unit"], rows)]
    out += [
        "## Env DEM settings (`ENV_DEM`)",
        "",
        "Where the DEM backends of the envs differ from the measurement defaults, per "
        "scene (`all`: every scene).",
        "",
    ]
    rows = [
        [scene, ", ".join(f"`{k}` = {fmt(v, 6)}" for k, v in kw.items()) or "—"]
        for scene, kw in D.ENV_DEM.items()
    ]
    out.append(table(["scene", "settings"], rows))
    return "\n".join(out)


#: the API reference: page -> modules documented on it
API_PAGES = {
    "analytic": ["catomenv.analytic", "catomenv.linkage"],
    "physics": ["catomenv.physics.sim", "catomenv.physics.state", "catomenv.physics.params"],
    "scenes": ["catomenv.scenes"],
    "measure": [
        "catomenv.measure.quasistatic",
        "catomenv.measure.adaptive",
        "catomenv.measure.efficiency",
    ],
    "fidelity": ["catomenv.fidelity.base", "catomenv.fidelity.select"],
    "envs": [
        "catomenv.envs.core",
        "catomenv.envs.spec",
        "catomenv.envs.vector",
        "catomenv.envs.dem_vector",
        "catomenv.envs.parallel",
    ],
    "integrations": ["catomenv.integrations.sb3", "catomenv.integrations.rllib"],
    "sweep": ["catomenv.sweep"],
    "config": ["catomenv.config", "catomenv.defaults", "catomenv.errors"],
    "baselines": ["catomenv.baselines"],
}


def api_page(page: str, modules: list[str]) -> str:
    out = [f"# {page}", ""]
    for m in modules:
        out += [f"::: {m}", ""]
    return "\n".join(out)


# --------------------------------------------------------------------------- results


def _agents_module(name: str):
    """``agents.<name>`` of the checkout (the scripts are not part of the installed package)."""
    sys.path[:0] = [str(ROOT), str(ROOT / "agents")]
    try:
        try:
            return importlib.import_module(f"agents.{name}")
        except ImportError:
            return importlib.import_module(name)
    finally:
        del sys.path[:2]


def rl_benchmark_report(rel: str = "rl-benchmark.json") -> str:
    """The report agents/benchmark.py writes (docs/rl-benchmark.md) for the JSON ``rel``."""
    d = load(rel)
    bench = _agents_module("benchmark")
    cfg = bench.load_config(str(ROOT / "configs" / "rl_benchmark.yaml"))
    meta = {k: d.get(k) for k in ("commit", "created", "command")}
    return bench.report_markdown(cfg, d["tasks"], meta)


def speed_vs_error_report(rel: str = "speed-vs-error.json") -> str:
    """The page ``catomenv bench accuracy`` writes (docs/speed-vs-error.md) for ``rel``."""
    from catomenv.bench import accuracy

    d = load(rel)
    return accuracy._markdown(d["rows"], d["meta"])


def render_rl_benchmark(rels: list[str]) -> str:
    """docs/rl-benchmark.json through agents/benchmark.py's own report renderer."""
    d = load(rels[0])
    title, _, body = rl_benchmark_report(rels[0]).partition("\n")
    body = body.replace("](rl-benchmark/", "](../rl-benchmark/")
    return f"{title}\n\n{provenance(d, rels[0])}\n{body}"


def render_speed_vs_error(rels: list[str]) -> str:
    d = load(rels[0])
    title, _, body = speed_vs_error_report(rels[0]).partition("\n")
    body = body.replace("](speed-vs-error.png", "](../speed-vs-error.png")
    fig = ""
    if "speed-vs-error.png" not in body and (DOCS / "speed-vs-error.png").exists():
        fig = "![speed against error of every setting](../speed-vs-error.png)\n\n"
    return f"{title}\n\n{provenance(d, rels[0])}\n{fig}{body}"


def _dem_row(rel):
    d = load(rel)
    y = d.get("yade") or {}
    return [
        f"`{rel.split('/')[-1]}`",
        d["n_bodies"],
        d["n_contacts"],
        1e9 / d["cpu_contact_updates_per_s"],
        1e9 / d["bare"]["cpu_contact_updates_per_s"],
        d["bytes_per_row"],
        y.get("contact_updates_per_s"),
        d.get("speedup_vs_yade"),
    ]


def render_performance(rels: list[str]) -> str:
    out = ["# Performance", "",
           "Every number on this page is read from the JSON files the benchmarks wrote "
           "(`catomenv bench ...`, `python -m agents.bench_multiagent`); all were run on the "
           "project's shared 2-core x86-64 machine, so compare CPU-time columns and rows of "
           "one run. The [command line reference](../reference/cli.md#benchmarks) lists every "
           "benchmark's options.", ""]  # fmt: skip
    dem = [r for r in rels if r.startswith("bench/dem-") and "small" not in r]
    out += ["## DEM kernel: bonded packings", "",
            "`catomenv bench dem` (13×13×10 packing) and `catomenv bench dem --nx 46 --ny 46 "
            "--nz 46 --steps 100`; `main` and `new` are two kernel versions run alternately "
            "in one session. Yade 2023.02a ran the same packing in the same process (wall "
            "time).", "",
            table(["JSON", "bodies", "contacts", "CPU ns per contact update",
                   "bare kernel CPU ns", "bytes per contact row", "Yade updates/s (wall)",
                   "× Yade (wall/wall)"], [_dem_row(r) for r in dem])]  # fmt: skip
    out += ["Runs:", "", provenance_table(dem)]
    small = [r for r in rels if "dem-small" in r]
    if small:
        out += [
            "## Small scene (7-body M-I)",
            "",
            "`catomenv bench dem --small`: the M-I "
            "measurement's scene, per DEM step, with the variants the bench runs.",
            "",
            "Runs:",
            "",
            provenance_table(small),
        ]
    for r in small:
        d = load(r)["small"]
        out += [f"### `{r}`", "",
                table(["variant", "bodies", "contacts", "CPU ns per step", "wall ns per step"],
                      [[k, v["n_bodies"], v["n_contacts"], v["cpu_ns_per_step"],
                        v["ns_per_step"]] for k, v in d.items()])]  # fmt: skip
    if "bench/configs.json" in rels:
        from catomenv.bench import configs

        d = load("bench/configs.json")
        out += ["## Per measured point, as a user runs it", "", provenance(d, "bench/configs.json"),
                "`catomenv bench configs --reconcile 3 --solvers relax,implicit`: every "
                "scene config of `configs/`; Yade 2023.02a runs the same program on the "
                "first points (`catomenv/bench/yade_scripts/scene_program.py`). The first "
                "table is the relaxation program (`solver: relax`, every config's default); "
                "the second runs each config again with `program.solver = implicit` "
                "(the scenes whose largest connected group of dynamic bodies has more than "
                "96 DOF, the elastic squares, run the explicit program there too, so their "
                "ratio is about 1). The keys are described in `catomenv.bench.configs`.", "",
                configs.markdown_table(d)]  # fmt: skip
    if "bench/env-dem-vector.json" in rels:
        d = load("bench/env-dem-vector.json")
        out += ["## DEM environments: single env and native vector env", "",
                provenance(d, "bench/env-dem-vector.json"),
                table(["scene", "fidelity", "time mode", "single env steps/s",
                       "vector env steps/s (workers)", "vector env steps/s (threads)", "copies",
                       "workers / single", "threads / single", "CPU s per wall s"],
                      [[r["scene"], r["fidelity"], r["time_mode"], r["single_steps_per_s"],
                        r["vector_steps_per_s"], r.get("vector_threads_steps_per_s"),
                        r["num_envs"], r.get("ratio"), r.get("ratio_threads"),
                        r.get("cpu_per_wall")] for r in d["rows"]])]  # fmt: skip
    if "bench/env-analytic.json" in rels:
        d = load("bench/env-analytic.json")
        out += ["## Analytic environments", "", provenance(d, "bench/env-analytic.json"),
                table(["scene", "fidelity", "single env steps/s", "vector env steps/s",
                       "copies"],
                      [[r["scene"], r["fidelity"], r.get("single_steps_per_s"),
                        r.get("vector_steps_per_s"), r.get("num_envs")]
                       for r in d["rows"]])]  # fmt: skip
    if "bench/multiagent.json" in rels:
        d = load("bench/multiagent.json")
        out += ["## Multi-agent rows for SB3 (parameter sharing)", "",
                provenance(d, "bench/multiagent.json"),
                "Rows per second of `NativeMultiAgentVecEnv` (one row per agent per copy) "
                "against SuperSuit's rows of `catomenv.parallel_env`, random actions.", "",
                table(["case", "copies", "rows", "native rows/s", "SuperSuit rows/s",
                       "native / SuperSuit"],
                      [[r["case"], r["copies"], r["rows"], r["native"], r["supersuit"],
                        r["native/supersuit"]] for r in d["env"]])]  # fmt: skip
    if "bench/solver.json" in rels:
        d = load("bench/solver.json")

        def ref(r, key, field):
            a = (r.get("against_reference") or {}).get(key)
            return a[field] if a else None

        out += ["## Implicit solver against the relaxation program", "",
                provenance(d, "bench/solver.json"),
                "`catomenv bench solver --reference`: the fixed schedule from elongation 0, "
                "one backend per solver side by side, CPU ms per quasi-static env step; "
                "`solved` increments the implicit solver solved itself (the others ran the "
                "explicit program: the first, snaps, jams, too large a scene); errors "
                "against the converged relaxation program (`catomenv.bench.solver."
                "REFERENCE`) as median and max of |F - F_ref|/|F_ref| and the increments "
                "more than 1 % off.", "",
                table(["scene", "fidelity", "relax ms", "implicit ms", "speedup", "solved",
                       "law evals per solved", "relax: median / max error",
                       "relax: >1 % at", "implicit: median / max error",
                       "implicit: >1 % at"],
                      [[r["scene"], r["fidelity"], r["relax_ms"], r["implicit_ms"],
                        r["speedup"], f"{r['solved']}/{r['steps']}", r["evals_per_solved"],
                        f"{fmt(ref(r, 'relax', 'median_rel'))} / "
                        f"{fmt(ref(r, 'relax', 'max_rel'))}",
                        ref(r, "relax", "over_1pct"),
                        f"{fmt(ref(r, 'implicit', 'median_rel'))} / "
                        f"{fmt(ref(r, 'implicit', 'max_rel'))}",
                        ref(r, "implicit", "over_1pct")] for r in d["rows"]])]  # fmt: skip
    handled = {
        "bench/solver.json",
        "bench/configs.json",
        "bench/env-dem-vector.json",
        "bench/env-analytic.json",
        "bench/multiagent.json",
        *[r for r in rels if r.startswith("bench/dem-")],
    }
    rest = [r for r in rels if r not in handled]
    if rest:  # a JSON without a section of its own: its scalars and tables as they are
        out += ["## Other benchmark runs", "", render_generic(rest)]
    return "\n".join(out)


def render_generic(rels: list[str]) -> str:
    """Any benchmark JSON: provenance, its scalars, and one table per list of records."""
    out = []
    for rel in rels:
        d = load(rel)
        out += [f"### `{rel}`", "", provenance(d, rel)]
        scal = [[f"`{k}`", v] for k, v in d.items() if isinstance(v, (int, float, str))]
        if scal:
            out.append(table(["key", "value"], scal))
        for k, v in d.items():
            if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                cols = [
                    c
                    for c in v[0]
                    if all(isinstance(x.get(c), (int, float, str, type(None))) for x in v)
                ]
                out += [f"`{k}`:", "", table(cols, [[x.get(c) for c in cols] for x in v])]
    return "\n".join(out)


def _bench_jsons() -> list[str]:
    return sorted(f"bench/{p.name}" for p in (DOCS / "bench").glob("*.json"))


#: result pages: (page under docs/results/, title, JSON files under docs/, renderer).
#: A new JSON: one line here (render_generic if it has no renderer of its own).
RESULTS = [
    ("rl-benchmark.md", "RL benchmark", ["rl-benchmark.json"], render_rl_benchmark),
    (
        "speed-vs-error.md",
        "Fidelity: speed against error",
        ["speed-vs-error.json"],
        render_speed_vs_error,
    ),
    ("performance.md", "Performance", None, render_performance),  # None: docs/bench/*.json
]
#: hand-written result pages (no JSON behind them), in the site's Results section
RESULT_PAGES_STATIC = [
    ("reproduction.md", "Reproduction of the paper"),
    ("stability.md", "Stability"),
    ("yade-reference.md", "Yade reference"),
]


STATIC_NOTE = (
    '!!! note "Provenance"\n'
    "    Written by hand: no result JSON stands behind this page. Its numbers come from "
    "the commands it names, run on the project's shared 2-core x86-64 machine; machine "
    "details, dates and commits: not recorded unless the text gives them.\n"
)


def static_result_page(page: str) -> str:
    """A hand-written result page with the provenance note after its title."""
    title, _, body = (DOCS / page).read_text().partition("\n")
    return f"{title}\n\n{STATIC_NOTE}\n{body}"


def result_pages() -> dict[str, str]:
    """Page name (under results/) -> Markdown."""
    out = {}
    for page, title, rels, render in RESULTS:
        rels = rels if rels is not None else _bench_jsons()
        md = render(rels)
        if not md.startswith("# "):
            md = f"# {title}\n\n" + md
        out[page] = md
    return out


# ---------------------------------------------------------------- headline results


def _task(d, name):
    return next(t for t in d["tasks"] if t["name"] == name)


#: where the headline results link: in the site (generated pages) and in the README
#: (the committed files of the repository, which GitHub renders)
SITE_LINKS = {
    "performance": "results/performance.md",
    "speed": "results/speed-vs-error.md",
    "rl": "results/rl-benchmark.md",
    "transfer": "transfer.md",
}
README_LINKS = {
    "performance": "docs/bench/README.md",
    "speed": "docs/speed-vs-error.md",
    "rl": "docs/rl-benchmark.md",
    "transfer": "docs/transfer.md",
}


def headlines(links: dict[str, str] = SITE_LINKS) -> list[str]:
    """Five headline results, each computed from its JSON, with a link to its page."""
    out = []
    # 1. DEM throughput against Yade (docs/bench/dem-new-*.json)
    a, b = load("bench/dem-new-1690-a.json"), load("bench/dem-new-1e5.json")
    out.append(
        f"**DEM kernel:** {sci(a['cpu_contact_updates_per_s'])} contact updates per CPU "
        f"second on a {a['n_bodies']}-module bonded packing, {a['speedup_vs_yade']:.1f}× "
        f"Yade 2023.02a's wall-time rate in the same run; {b['speedup_vs_yade']:.1f}× at "
        f"{b['n_bodies']:,} modules ([performance]({links['performance']}))."
    )
    # 2. per measured point against Yade on the same program (docs/bench/configs.json)
    c = load("bench/configs.json")["configs"]
    rat = [
        r["ratios"]["cpu_per_point"]
        for r in c.values()
        if r.get("ratios") and r["ratios"].get("cpu_per_point")
    ]
    out.append(
        f"**Measured points:** on every scene config of the paper ({len(c)}), Yade running "
        f"the same quasi-static program costs {min(rat):.0f}-{max(rat):.0f}× our CPU time "
        f"per measured force ([performance]({links['performance']}))."
    )
    # 3. the fidelity ladder (docs/speed-vs-error.json)
    rows = load("speed-vs-error.json")["rows"]
    sq = {(r["level"], r["setting"]): r for r in rows if r["scene"] == "square"}
    rf = sq.get(("rigid-frames", "default"))
    if rf:
        out.append(
            f"**Fidelity ladder:** on Fig. 8's square actuator the rigid-frames level is "
            f"{rf['speedup_vs_elastic_default']:.2f}× faster than the elastic DEM, "
            f"{100 * rf['error_off2r']:.2g} % off the reference away from the lattice "
            f"positions and {100 * rf['error']:.2g} % over the whole curve"
            + (f" (where {ref['uncertified']} of the reference's points, at the lattice "
               f"positions, are not certified)" if (ref := sq.get(("elastic", "ref")))
               and ref.get("uncertified") else "")
            + f" ([speed vs error]({links['speed']}))."
        )
    # 4. RL, rigid model with an energy cost (docs/rl-benchmark.json)
    d = load("rl-benchmark.json")
    t = _task(d, "pump10-energy")
    p, f, g = t["policies"]["ppo"], t["policies"]["fixed"], t["policies"]["greedy"]
    out.append(
        f"**RL where learning has room:** on the pump with an energy cost "
        f"(`{t['name']}`), PPO returns {p['mean']:.3g} ± {p['std']:.2g} over {p['n']} seeds "
        f"against {f['mean']:.3g} for the paper's fixed rule ({p['mean'] / f['mean']:.2f}×; "
        f"one-step greedy look-ahead {g['mean']:.3g}) "
        f"([RL benchmark]({links['rl']}))."
    )
    # 5. RL in the DEM: a verified gain (analytic-trained policies run in the DEM, every
    # seed re-checked) and the gain that the re-check on fine loading paths removed
    t = _task(d, "pump10-energy-dem")
    p, f, rc = t["policies"]["ppo"], t["policies"]["fixed"], t["recheck"]
    c, fine = rc["rigid-frames converged"], rc["rigid-frames implicit n=128"]
    bad = sum(v for k, v in c["ppo"]["statuses"].items() if k in ("budget", "indeterminate"))
    n_pts = sum(c["ppo"]["statuses"].values())
    ft = _task(d, "pump10-energy-dem-ft")
    q, qr = ft["policies"]["ppo"], ft["recheck"]
    qc, qf = qr["rigid-frames converged"]["ppo"], qr["rigid-frames implicit n=128"]["ppo"]
    ft_txt = (f"; trained {q['train_env_steps'][0] // 1000}k steps more in the DEM, "
              f"{q['mean']:.3g} ± {q['std']:.2g} (converged {qc['return']:.3g} ± "
              f"{qc['std']:.2g}, 128 sub-increments {qf['return']:.3g} ± {qf['std']:.2g})")
    sc = _task(d, "pump10-energy-dem-scratch")
    sp, sr = sc["policies"]["ppo"], sc["recheck"]
    sc_c, sc_f = sr["rigid-frames converged"], sr["rigid-frames implicit n=128"]
    ft_txt += (f"; trained from scratch in the DEM ({sp['n']} seeds × "
               f"{sp['train_env_steps'][0] // 1000}k env steps), {sp['mean']:.3g} ± "
               f"{sp['std']:.2g} (converged {sc_c['ppo']['return']:.3g} ± "
               f"{sc_c['ppo']['std']:.2g} against {sc_c['fixed']['return']:.3g}, 128 "
               f"sub-increments {sc_f['ppo']['return']:.3g} ± {sc_f['ppo']['std']:.2g})")
    u = _task(d, "pump4-rigid-frames-mu0.3")
    uf = u["recheck"]["rigid-frames implicit n=512"]
    out.append(
        f"**RL in the DEM, re-checked:** PPO trained on the rigid model of `pump10-energy` "
        f"and run unchanged in the DEM (rigid frames, implicit solver) returns "
        f"{p['mean']:.3g} ± {p['std']:.2g} over {p['n']} seeds against the rule's "
        f"{f['mean']:.3g} ({p['mean'] / f['mean']:.2f}×); re-run with the converged "
        f"relaxation program {c['ppo']['return']:.3g} ± {c['ppo']['std']:.2g} against "
        f"{c['fixed']['return']:.3g} ({bad} of {n_pts} points not certified), on a 128 "
        f"sub-increment path {fine['ppo']['return']:.3g} against {fine['fixed']['return']:.3g}"
        f"{ft_txt}. PPO trained in the DEM of the pump Nz = 4 at mu = 0.3 beat the rule "
        f"({u['policies']['ppo']['mean']:.3g} against {u['policies']['fixed']['mean']:.3g}) "
        f"only because the env's coarse path locked the column at its dead centre: on a "
        f"fine path the rule gives the rigid model's {uf['fixed']['return']:.3g} and the "
        f"policies {uf['ppo']['return']:.3g} ± {uf['ppo']['std']:.2g} "
        f"([RL benchmark]({links['rl']}))."
    )
    return out


def ppo_throughput() -> str:
    """The README's sentence on the implicit solver inside PPO (docs/bench/ppo-dem-solver.json)."""
    d = load("bench/ppo-dem-solver.json")
    r = {x["solver"]: x["steps_per_s"] for x in d["rows"] if x["workers"] == 0}
    return (
        f"DEM envs also take `solver=\"implicit\"`: each increment's equilibrium solved by "
        f"Newton-Raphson on the same contact law (speed and agreement per scene: `catomenv "
        f"bench solver --reference`). Inside SB3 PPO on `{d['task']}` (the RL benchmark's "
        f"training setup) it runs {r['implicit']:.0f} env steps/s against {r['relax']:.0f} "
        f"with `relax` ({r['implicit'] / r['relax']:.1f}×; `python -m agents.ppo_throughput`)"
        + rllib_throughput() + ".\n"
    )


def rllib_throughput() -> str:
    """The RLlib clause of the README's solver sentence (docs/bench/ppo-dem-solver-rllib.json,
    if present)."""
    if not (DOCS / "bench/ppo-dem-solver-rllib.json").exists():
        return ""
    d = load("bench/ppo-dem-solver-rllib.json")
    parts = []
    for w in sorted({x["workers"] for x in d["rows"]}):
        r = {x["solver"]: x["steps_per_s"] for x in d["rows"] if x["workers"] == w}
        if "relax" in r and "implicit" in r:
            who = "in the driver" if w == 0 else f"with {w} env runners"
            parts.append(f"{r['implicit']:.0f} against {r['relax']:.0f} {who}")
    return ("; inside RLlib PPO " + ", ".join(parts) + " (`--engine rllib`)") if parts else ""


def transfer_summary(links: dict) -> str:
    """The README's sentence on per-catom transfer (docs/transfer.json)."""
    d = load("transfer.json")
    t = next(x for x in d["tasks"] if x["name"] == "pump-energy")
    sizes = sorted(int(k) for k in t["sizes"])
    wins = [n for n in sizes if "nb" in t["sizes"][str(n)]["runs"]
            and t["sizes"][str(n)]["runs"]["nb"]["return"]["mean"] > t["sizes"][str(n)]["rule"]]
    big = t["sizes"][str(sizes[-1])]
    out = (f"Per-catom policies trained small, run at any size, with failed modules "
           f"(`python -m agents.transfer`): the neighbourhood policy trained on the pump at "
           f"Nz = 6 (energy cost, 5 seeds) beats the fixed rule zero-shot at {len(wins)} of "
           f"{len(sizes)} sizes up to Nz = {sizes[-1]} ({big['runs']['nb']['return']['mean']:.3g}"
           f" against {big['rule']:.3g} there)")
    groups = _agents_module("transfer").dem_summary(d.get("dem", []))
    fail = [g for g in groups if (g["task"], g["run"], g["fidelity"])
            == ("pump-lift-energy", "nb-fail-random", "elastic converged")]  # fmt: skip
    sq = [g for g in groups if (g["task"], g["run"], g["fidelity"], g["size"])
          == ("square-lift-energy", "nb-200k", "elastic", "Nz=8, Nx=2")]  # fmt: skip
    if fail:
        above = sum(g["above_rule"] for g in fail)
        n = sum(g["policy"]["n"] for g in fail)
        out += (f"; in the DEM (converged re-check) the pump lift policy trained with random "
                f"sizes and failed fractions beats it in {above} of {n} seed-size runs, "
                f"failed modules included")
    if sq:
        g = sq[0]
        out += (f", and the square lift policy trained at 4x1 beats it at 8x2 in the elastic "
                f"DEM ({g['policy']['mean']:.3g} ± {g['policy']['std']:.2g} against "
                f"{g['rule']:.3g}, {g['above_rule']} of {g['policy']['n']} seeds)")
    return out + f" ([docs/transfer.md]({links['transfer']})).\n"


def readme_blocks() -> dict[str, str]:
    """The README's generated blocks, by marker name."""
    return {
        "env-table": env_table(site=False),
        "solver": ppo_throughput(),
        "transfer": transfer_summary(README_LINKS),
        "headlines": "\n".join(f"{i}. {h}" for i, h in enumerate(headlines(README_LINKS), 1))
        + "\n",
    }


# ------------------------------------------------------------------------ site index

#: README link -> site page (None: the file is not part of the site; the link is dropped)
README_TO_SITE = {
    "docs/rl-benchmark.md": "results/rl-benchmark.md",
    "docs/speed-vs-error.md": "results/speed-vs-error.md",
    "docs/bench/README.md": "results/performance.md",
    "docs/guides/": "guides/training.md",
    "CHANGELOG.md": "changelog.md",
    "CITATION.cff": None,
    "LICENSE": None,
    **{f"catomenv/envs/{scene}.py": f"envs/{page}.md" for _, scene, page in ENV_PAGES},
    "catomenv/envs/parallel.py": f"envs/{PARALLEL_PAGE}.md",
}


def site_index() -> str:
    """The site's home page: the README with its links pointed at the site's pages."""
    text = (ROOT / "README.md").read_text()

    def repl(m: re.Match) -> str:
        bang, label, target = m.group(1), m.group(2), m.group(3)
        path, hash_, anchor = target.partition("#")
        if "://" in path:
            return m.group(0)
        if path in README_TO_SITE:
            new = README_TO_SITE[path]
            return label if new is None else f"{bang}[{label}]({new}{hash_}{anchor})"
        if path.startswith("docs/"):
            return f"{bang}[{label}]({path[len('docs/') :]}{hash_}{anchor})"
        return label  # a repository file outside the site

    return re.sub(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)", repl, text)
