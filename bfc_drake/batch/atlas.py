"""`bfc-drake atlas`: the largest push each controller survives, per direction and model error.

For each controller (`compare.CONTROLLERS`, built by `compare.controller_variants`: the
scenario's BFC, the constrained BFC with the QP fields of its `<scenario>_constrained.yaml`,
the feet-damping baseline, and whatever `compare` adds), each stiffness error of
the controller's model (`model_error.stiffness`) and each horizontal direction θ
(0° = +x, forward; 90° = +y, left), the magnitude of the scenario's pushes is
bisected (`PushBisection`) between 0 and `max_push` to `resolution` N: every push of
the scenario keeps its body, start and duration and gets the force
magnitude·(cos θ, sin θ, 0). A probe survives when its run's verdict is in
`SURVIVAL[criterion]`. The bisection assumes survival is monotone in the magnitude,
and that the unpushed run survives (it is not run).

All cells bisect at once: each cell's next probe is submitted as soon as its last
one returns, so the workers stay busy. Writes `atlas.json`, `atlas.md`,
`atlas_polar.png` (max push against direction, one curve per controller, one panel
per stiffness error) and `atlas_heatmap.png` (max push against stiffness error and
direction, one panel per controller).

The reference of every cell is the capture-point limit of its direction
(`capture_limit`): the largest push the ankle strategy of the linear inverted pendulum can
stop, and the friction limit where that is smaller. atlas.json's `capture_limit` holds
them per direction; atlas.md gives each cell as its fraction of the limit; the polar plot
draws the limit as a dashed ring. `render_atlas` writes atlas.md and the plots again from
an atlas.json (also one written before the limit existed) without running a probe.
"""

import collections
import dataclasses as dc
import json
import math
import time
from pathlib import Path

from bfc_drake.batch.tasks import STATUS_DONE, ScenarioTask

SURVIVAL = {
    "stood": ("stood",),  # the project's verdict: no fall, no lost contact, no sliding
    "upright": ("stood", "slid", "lost_contact"),  # only a fall (or an error) counts
}


@dc.dataclass
class PushBisection:
    """Bisection of one cell's largest survived push, on a grid of `resolution` N.

    `lo` is the largest magnitude known to survive (0 at first: the unpushed run,
    assumed), `hi` the smallest known to fail (`max_push` at first, assumed and not
    run: if every probe survives the result is `at_bracket_top`). Probes are grid
    points strictly between them; it ends when `hi - lo <= resolution`.
    """

    max_push: float
    resolution: float
    lo: float = 0.0
    hi: float | None = None
    probes: list = dc.field(default_factory=list)  # (magnitude, survived, verdict)
    error: str | None = None
    failed_magnitude: float | None = None  # the probe that ended the cell with `error`

    def __post_init__(self):
        if not (self.resolution > 0 and self.max_push > 0):
            raise ValueError("max_push and resolution must be positive")
        steps = math.ceil(self.max_push / self.resolution - 1e-9)
        self.max_push = steps * self.resolution  # the bracket's top on the grid
        if self.hi is None:
            self.hi = self.max_push

    @property
    def done(self) -> bool:
        return self.error is not None or self.hi - self.lo <= self.resolution * (1 + 1e-9)

    def next_magnitude(self) -> float | None:
        """The next magnitude to run, or None when the cell is done."""
        if self.done:
            return None
        steps = round((self.hi - self.lo) / self.resolution)
        return self.lo + (steps // 2) * self.resolution

    def record(self, magnitude: float, survived: bool, verdict: str = "") -> None:
        self.probes.append((magnitude, bool(survived), verdict))
        if survived:
            self.lo = max(self.lo, magnitude)
        else:
            self.hi = min(self.hi, magnitude)

    @property
    def at_bracket_top(self) -> bool:
        """Every probe survived: the largest push is at least `lo`, perhaps beyond `max_push`."""
        return not any(not s for _, s, _ in self.probes)

    def max_probes(self) -> int:
        return max(0, math.ceil(math.log2(max(1.0, (self.hi - self.lo) / self.resolution))))


def search(bisections: dict, submit, completions) -> None:
    """Drive every bisection to its end.

    `submit(key, magnitude)` starts a probe of cell `key`; `completions` yields
    `(key, magnitude, survived, verdict, error)` as probes finish (and may see probes
    submitted while it is being iterated). A probe with an `error` (its task raised,
    timed out or lost its worker) ends its cell with that error.
    """
    for key, b in bisections.items():
        m = b.next_magnitude()
        if m is not None:
            submit(key, m)
    for key, magnitude, survived, verdict, error in completions:
        b = bisections[key]
        if error is not None:
            b.error, b.failed_magnitude = f"{exact(magnitude)} N: {error}", magnitude
            continue
        b.record(magnitude, survived, verdict)
        m = b.next_magnitude()
        if m is not None:
            submit(key, m)


def search_in_process(bisections: dict, survives) -> None:
    """`search` with `survives(key, magnitude) -> bool` called in this process (tests)."""
    queue = collections.deque()

    def completions():
        while queue:
            key, m = queue.popleft()
            ok = bool(survives(key, m))
            yield key, m, ok, "stood" if ok else "fell", None

    search(bisections, lambda key, m: queue.append((key, m)), completions())


def pushed_scenario(scenario, magnitude: float, direction_deg: float):
    """The scenario with each push's force set to `magnitude` along `direction_deg`."""
    import copy

    s = copy.deepcopy(scenario)
    th = math.radians(direction_deg)
    for p in s.pushes:
        p.force = [magnitude * math.cos(th), magnitude * math.sin(th), 0.0]
    return s


def controller_scenarios(scenario_path: Path, controllers, overrides, label: str) -> dict:
    """{controller: Scenario} of the atlas (`compare.controller_variants` of the scenario
    with `overrides`), loaded and validated before any run."""
    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.config.loading import load_scenario
    from bfc_drake.experiments.compare import controller_variants

    scenario = load_scenario(scenario_path, overrides)
    if not scenario.pushes:
        raise ScenarioError(f"{label}: field 'pushes': the atlas scales the scenario's pushes; it has none")
    try:
        return controller_variants(scenario, controllers)
    except ValueError as e:
        field = "stabilizer" if "stabilizer" in str(e) else "--controllers"
        raise ScenarioError(f"{label}: field '{field}': {e}") from None


def controller_names() -> tuple[str, ...]:
    """The controllers an atlas can run: `compare.CONTROLLERS` (imported when asked: it
    brings pydrake)."""
    from bfc_drake.experiments.compare import CONTROLLERS

    return tuple(CONTROLLERS)


def controller_label(name: str) -> str:
    """`compare.LABELS[name]`, or the name (an atlas.json of a controller compare has no more)."""
    from bfc_drake.experiments.compare import LABELS

    return LABELS.get(name, name)


TUNED_BY_FILE = ("constrained", "mpc")  # compare's variants tuned by scenarios/<name>_<controller>.yaml


def default_controllers(scenario_path: Path) -> list[str]:
    """Every controller of `compare.CONTROLLERS`; one of `TUNED_BY_FILE` only when the scenario is
    that variant or the repository has its tuned `<scenario>_<controller>.yaml`."""
    from bfc_drake.config.loading import load_scenario
    from bfc_drake.resources import SCENARIOS_DIR

    name = load_scenario(scenario_path).name
    paper = name
    for c in TUNED_BY_FILE:
        paper = paper.removesuffix(f"_{c}")

    def tuned(c):
        return name.endswith(f"_{c}") or (SCENARIOS_DIR / f"{paper}_{c}.yaml").is_file()

    return [c for c in controller_names() if c not in TUNED_BY_FILE or tuned(c)]


def exact(x: float) -> str:
    """A number's exact text: the shortest that reads back as the same float (`repr`), without
    a trailing `.0`. Distinct floats get distinct text, so distinct probes distinct folders."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def probe_dir(out: Path, controller: str, error: float, direction: float, magnitude: float) -> Path:
    """The run folder of one probe: `runs/<controller>/e<error>/d<direction>/<magnitude>N`."""
    return (Path(out) / "runs" / controller / f"e{exact(error)}" / f"d{exact(direction)}"
            / f"{exact(magnitude)}N")


def probe_name(base: str, error: float, direction: float, magnitude: float) -> str:
    """The probe's scenario name: `base` and its exact error, direction and magnitude, within
    the 100 characters of a scenario name (`base` shortened if need be)."""
    suffix = f"_e{exact(error)}_d{exact(direction)}_f{exact(magnitude)}"
    return base[:max(1, 100 - len(suffix))] + suffix


MAX_STIFFNESS_ERRORS = 100  # model-error levels per atlas (a row each in the heat map)


@dc.dataclass
class AtlasPlan:
    """What an atlas will run, checked before any run (`plan_atlas`)."""

    scenario_path: Path
    controllers: list
    stiffness_errors: list
    angles: list
    resolution: float
    max_push: float
    variants: dict  # (controller, stiffness error) -> Scenario, before the push is set
    first: object  # the first controller's scenario

    @property
    def cells(self) -> list:
        return [(c, e, a) for c in self.controllers for e in self.stiffness_errors for a in self.angles]

    @property
    def steps(self) -> int:
        """Probes per cell at most."""
        return PushBisection(self.max_push, self.resolution).max_probes()


def _rename_field(e, field: str, option: str):
    from bfc_drake.config.errors import ScenarioError

    return ScenarioError(str(e).replace(f"field '{field}'", f"field '{option}'"))


def plan_atlas(scenario_path: Path, controllers, directions=8, stiffness_errors=None, resolution=10.0,
               max_push=None, duration=None, overrides=(), label: str = "") -> AtlasPlan:
    """Load and check everything an atlas needs, before any run: its scenarios (a value given
    by an option is named by the option: `--duration`, `--stiffness-errors`), the bisection's
    steps per cell (at most `limits.MAX_BISECTION_STEPS`) and the runs it may take (at most
    `limits.MAX_PLANNED_RUNS`). Raises `ScenarioError`."""
    from bfc_drake.batch.limits import MAX_BISECTION_STEPS, bisection_steps, check_planned_runs
    from bfc_drake.config.command_line import check_motion_fits
    from bfc_drake.config.errors import ScenarioError

    label = label or str(scenario_path)
    scenario_path = Path(scenario_path)
    overrides = list(overrides)
    base = controller_scenarios(scenario_path, controllers, overrides, label)  # --set's own fields
    if duration is not None:
        for variant in base.values():  # a motion cut short is --duration's, not the file's
            check_motion_fits(variant, duration, label, "--duration")
        overrides.append(f"duration={duration!r}")
        try:
            base = controller_scenarios(scenario_path, controllers, overrides, label)
        except ScenarioError as e:
            raise _rename_field(e, "duration", "--duration") from None
    first = next(iter(base.values()))
    if stiffness_errors is None:
        stiffness_errors = [first.model_error.stiffness]
    stiffness_errors = [float(e) for e in stiffness_errors]
    if len(stiffness_errors) > MAX_STIFFNESS_ERRORS:
        raise ScenarioError(f"{label}: field '--stiffness-errors': at most {MAX_STIFFNESS_ERRORS} levels, "
                            f"got {len(stiffness_errors)}")
    twice = sorted({e for e in stiffness_errors if stiffness_errors.count(e) > 1})
    if twice:  # one cell each: a level given twice would share its cells and folders
        raise ScenarioError(f"{label}: field '--stiffness-errors': each level once; given twice: "
                            f"{', '.join(exact(e) for e in twice)}")
    if max_push is None:
        max_push = 2 * max(math.hypot(*p.force[:2]) for p in first.pushes)
        if not max_push > 0:
            raise ScenarioError(f"{label}: field 'pushes': every push is vertical or zero; give --max-push")
    steps = bisection_steps(max_push, resolution)
    if steps > MAX_BISECTION_STEPS:
        raise ScenarioError(
            f"{label}: field '--resolution': {resolution!r} N needs {steps} bisection steps per cell "
            f"(ceil(log2({max_push:g} / {resolution!r}))); at most {MAX_BISECTION_STEPS}, i.e. a "
            f"resolution of at least {max_push / 2**MAX_BISECTION_STEPS:.3g} N for this --max-push")
    angles = [360.0 * k / directions for k in range(directions)]
    cells = len(controllers) * len(stiffness_errors) * len(angles)
    check_planned_runs(label, "--directions, --stiffness-errors, --resolution", cells * steps,
                       f"{len(controllers)} controller(s) x {len(stiffness_errors)} stiffness error(s) x "
                       f"{len(angles)} direction(s) x up to {steps} bisection steps")
    variants = {}
    for e in stiffness_errors:
        try:
            by = controller_scenarios(scenario_path, controllers,
                                      overrides + [f"model_error.stiffness={e!r}"], label)
        except ScenarioError as err:
            raise _rename_field(err, "model_error.stiffness", "--stiffness-errors") from None
        for c in controllers:
            variants[(c, e)] = by[c]
    return AtlasPlan(scenario_path, list(controllers), stiffness_errors, angles, resolution, max_push,
                     variants, first)


def atlas(scenario_path: Path, out: Path, cluster, controllers=None, directions=8,
          stiffness_errors=None, resolution=10.0, max_push=None, duration=None, criterion="stood",
          overrides=(), timeout=None, progress=True, command: str = "", label: str = "",
          plan: AtlasPlan | None = None, resume: bool = False) -> dict:
    """Run the atlas on `cluster` (a started `runner.BatchCluster`); write its files.

    `plan` (from `plan_atlas` with these arguments) saves planning it again; `controllers`
    None: `default_controllers`; `resume`: reuse the finished probes an earlier atlas of
    the same plan left in `out` (`atlas_resume`)."""
    from bfc_drake.batch.atlas_resume import replay_finished_probes
    from bfc_drake.batch.capture_limit import scenario_capture_limits
    from bfc_drake.batch.runner import Batch
    from bfc_drake.config.loading import dump_scenario

    out = Path(out)
    if plan is None:
        if controllers is None:
            controllers = default_controllers(scenario_path)
        plan = plan_atlas(scenario_path, controllers, directions, stiffness_errors, resolution, max_push,
                          duration, overrides, label)
    controllers, stiffness_errors, angles = plan.controllers, plan.stiffness_errors, plan.angles
    max_push, variants, first = plan.max_push, plan.variants, plan.first
    limits = scenario_capture_limits(first, angles)  # before any run: no result lost to it
    bisections = {key: PushBisection(max_push, resolution) for key in plan.cells}
    budget = {key: b.max_probes() for key, b in bisections.items()}  # the progress bar's total
    finished = set()
    batch = Batch(cluster, total=sum(budget.values()), desc="atlas", progress=progress)
    survive = SURVIVAL[criterion]
    folders = {}  # (cell, magnitude) -> the probe's run folder
    ran = set()  # (cell, magnitude) of the probes whose run wrote its folder

    def probe(key, magnitude):
        """(its folder, its scenario's YAML) of a probe."""
        c, e, a = key
        s = pushed_scenario(variants[(c, e)], magnitude, a)
        s.name = probe_name(s.name, e, a, magnitude)
        folder = probe_dir(out, c, e, a, magnitude)
        folders[(key, magnitude)] = folder
        return folder, dump_scenario(s)

    reused = 0
    if resume:
        reused = replay_finished_probes(bisections, probe, lambda verdict: verdict in survive)
        for key, b in bisections.items():
            ran.update((key, m) for m, _, _ in b.probes)
            if b.done:  # the whole cell reused: nothing of its budget is left to run
                finished.add(key)
                batch.progress.add_total(len(b.probes) - budget[key])
        batch.progress.add_total(-reused)

    def submit(key, magnitude):
        c, e, a = key
        folder, scenario_yaml = probe(key, magnitude)
        batch.submit(ScenarioTask(
            key=f"{c}/e{exact(e)}/d{exact(a)}/{exact(magnitude)}N", scenario_yaml=scenario_yaml,
            out_dir=str(folder.resolve()), record=False, wall_time_limit=timeout,
            info={"cell": [c, e, a], "magnitude": magnitude}))

    def completions():
        for r in batch.results():
            c, e, a = r.info["cell"]
            if r.metrics:
                ran.add(((c, e, a), r.info["magnitude"]))
            bad = r.status != STATUS_DONE or r.verdict in ("error", "interrupted", "timed_out")
            yield ((c, e, a), r.info["magnitude"], r.verdict in survive, r.verdict,
                   f"{r.status}, {r.verdict}: {r.error}" if bad else None)
            b = bisections[(c, e, a)]
            if b.done and (c, e, a) not in finished:  # fewer probes than the bound: shrink the total
                finished.add((c, e, a))
                batch.progress.add_total(len(b.probes) + (1 if b.error else 0) - budget[(c, e, a)])

    t0 = time.perf_counter()
    search(bisections, submit, completions())
    wall = time.perf_counter() - t0
    cells = [{"controller": c, "stiffness_error": e, "direction_deg": a,
              "max_survived_n": b.lo, "first_failure_n": None if b.at_bracket_top else b.hi,
              "at_bracket_top": b.at_bracket_top, "error": b.error,
              "failed_probe": None if b.failed_magnitude is None else {
                  "magnitude_n": b.failed_magnitude,
                  "run_dir": (str(folders[((c, e, a), b.failed_magnitude)].relative_to(out))
                              if ((c, e, a), b.failed_magnitude) in ran else None)},
              "probes": [{"magnitude_n": m, "survived": s, "verdict": v,
                          "run_dir": str(folders[((c, e, a), m)].relative_to(out))}
                         for m, s, v in b.probes]}
             for (c, e, a), b in bisections.items()]
    result = {
        "scenario": first.name, "scenario_file": str(scenario_path), "command": command,
        "controllers": list(controllers), "stiffness_errors": list(stiffness_errors),
        "directions_deg": angles, "resolution_n": resolution, "max_push_n": max_push,
        "duration_s": first.duration, "criterion": criterion, "survives_verdicts": list(survive),
        "pushes": [{"body": p.body, "start": p.start, "duration": p.duration} for p in first.pushes],
        "runs": sum(len(c["probes"]) for c in cells), "reused_probes": reused, "wall_time_s": wall,
        "cluster": cluster.describe(),
        "overrides": list(overrides),
        "capture_limit": limits.to_json(),
        "cells": cells,
    }
    write_atlas(result, out)
    return result


ATLAS_KEYS = ("scenario", "controllers", "stiffness_errors", "directions_deg", "max_push_n", "cells")
CELL_KEYS = ("controller", "stiffness_error", "direction_deg", "max_survived_n", "at_bracket_top", "error")
RING_STEP_DEG = 1.0  # the polar plot's limit curve, sampled between the atlas's directions


def write_atlas(result: dict, out: Path) -> None:
    """atlas.json, atlas.md, atlas_polar.png and atlas_heatmap.png of `result` in `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "atlas.json").write_text(json.dumps(result, indent=2))
    (out / "atlas.md").write_text(atlas_markdown(result))
    polar_plot(result, out / "atlas_polar.png")
    heat_map(result, out / "atlas_heatmap.png")


def read_atlas(path: Path) -> dict:
    """The atlas of an atlas.json; `ScenarioError` naming the file if it is missing or not an atlas."""
    from bfc_drake.config.errors import ScenarioError

    path = Path(path)
    try:
        result = json.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a folder, not an atlas.json") from None
    except OSError as e:
        raise ScenarioError(f"{path}: cannot be read ({e.strerror})") from None
    except ValueError as e:  # not JSON, or not text
        raise ScenarioError(f"{path}: not an atlas.json of bfc-drake atlas (not JSON: {e})") from None
    missing = [k for k in ATLAS_KEYS if k not in result] if isinstance(result, dict) else list(ATLAS_KEYS)
    if not missing:
        cells = result["cells"] if isinstance(result["cells"], list) else [None]
        missing = [f"cells[{i}].{k}" for i, c in enumerate(cells) for k in CELL_KEYS
                   if not isinstance(c, dict) or k not in c][:1]
    if missing:
        raise ScenarioError(f"{path}: not an atlas.json of bfc-drake atlas (no {', '.join(missing)})")
    return result


def render_atlas(atlas_json_path: Path, out_dir: Path | None = None) -> dict:
    """Write atlas.md and the plots of an atlas.json again, without running a probe, into
    `out_dir` (default: the json's folder), with atlas.json and its `capture_limit`.

    An atlas.json written before the capture-point limit existed gets it from its scenario
    (`scenario_file`, as given or in the repository, with the `--set`s of its `command`) and
    the duration of its longest push (`capture_limit.atlas_scenario_limits`)."""
    path = Path(atlas_json_path)
    result = read_atlas(path)
    if "capture_limit" not in result:
        from bfc_drake.batch.capture_limit import atlas_scenario_limits

        result["capture_limit"] = atlas_scenario_limits(result, path).to_json()
    out = path.parent if out_dir is None else Path(out_dir)
    if out.resolve() != path.parent.resolve():
        result["rendered_from"] = str(path)  # the cells' run_dir are relative to its folder
    write_atlas(result, out)
    return result


def capture_limits_of(result: dict):
    """The atlas's `capture_limit.CaptureLimits`, or None (an atlas.json from before it)."""
    from bfc_drake.batch.capture_limit import CaptureLimits

    data = result.get("capture_limit")
    return None if data is None else CaptureLimits.from_json(data)


def _cell_text(cell, limit: float | None = None) -> str:
    if cell["error"]:
        return "error"
    text = ("≥ " if cell["at_bracket_top"] else "") + f"{cell['max_survived_n']:g}"
    if limit is not None and 0 < limit < math.inf:
        text += f" ({cell['max_survived_n'] / limit:.2f})"
    return text


def atlas_markdown(result: dict) -> str:
    angles = result["directions_deg"]
    limits = capture_limits_of(result)
    by_angle = limits.by_direction() if limits is not None else {}
    effective = {a: by_angle[a].effective_limit_n for a in angles if a in by_angle}
    pushes = ", ".join(f"{p['body']} at {p['start']:g} s for {p['duration']:g} s" for p in result["pushes"])
    lines = [f"# Push atlas: {result['scenario']}", "",
             f"`{result['command']}`: the largest push survived (N) per direction (0° = +x forward, "
             f"90° = +y left), bisected between 0 and {result['max_push_n']:g} N to "
             f"{result['resolution_n']:g} N; every push of the scenario "
             f"({pushes}) "
             f"scaled to that magnitude; runs of {result['duration_s']:g} s; survived = verdict in "
             f"{result['survives_verdicts']}. {result['runs']} runs, {result['wall_time_s']:.0f} s on "
             f"{result['cluster']}. \"≥\": survived the largest magnitude tried.", ""]
    extra = " min / limit |" if effective else ""
    lines += ["| controller | stiffness error | " + " | ".join(f"{a:g}°" for a in angles) + " | min | mean |"
              + extra, "|---|---|" + "---|" * (len(angles) + 2 + bool(effective))]
    by = {(c["controller"], c["stiffness_error"], c["direction_deg"]): c for c in result["cells"]}
    for ctrl in result["controllers"]:
        for e in result["stiffness_errors"]:
            cells = [by[(ctrl, e, a)] for a in angles]
            values = [c["max_survived_n"] for c in cells if not c["error"]]
            stats = (f"{min(values):g} | {sum(values) / len(values):.0f}" if values else "- | -")
            row = (f"| {ctrl} | {100 * e:g} % | " + " | ".join(_cell_text(c, effective.get(a))
                                                             for c, a in zip(cells, angles, strict=True))
                   + f" | {stats} |")
            if effective:
                fractions = [c["max_survived_n"] / effective[a] for c, a in zip(cells, angles, strict=True)
                             if not c["error"] and 0 < effective[a] < math.inf]
                row += f" {min(fractions):.2f} |" if fractions else " - |"
            lines.append(row)
    if limits is not None:
        def limit_row(name, values):
            return (f"| {name} | - | " + " | ".join(f"{v:.0f}" for v in values)
                    + f" | {min(values):.0f} | {sum(values) / len(values):.0f} | |")

        lines.append(limit_row("capture-point limit (ankle strategy)", [by_angle[a].limit_n for a in angles]))
        if any(by_angle[a].binding == "friction" for a in angles):
            lines.append(limit_row("friction limit", [by_angle[a].friction_limit_n for a in angles]))
        lines += ["", limits.describe()]
    lines += ["", "Controllers: " + "; ".join(f"{c}: {controller_label(c)}" for c in result["controllers"])
              + "."]
    errors = [c for c in result["cells"] if c["error"]]
    if errors:
        lines += ["", "Cells ended by a failed probe:"]
        lines += [f"- {c['controller']}, {100 * c['stiffness_error']:g} %, {c['direction_deg']:g}°: "
                  f"{c['error']}" for c in errors]
    return "\n".join(lines) + "\n"


def polar_plot(result: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    errors = result["stiffness_errors"]
    fig, axes = plt.subplots(1, len(errors), subplot_kw={"projection": "polar"},
                             figsize=(4.5 * len(errors), 4.5), squeeze=False)
    by = {(c["controller"], c["stiffness_error"], c["direction_deg"]): c for c in result["cells"]}
    angles = result["directions_deg"]
    limits = capture_limits_of(result)
    top = result["max_push_n"]
    if limits is not None:  # the limit's ring, sampled finer than the atlas's directions
        ring = limits.at(np.arange(0.0, 360.0 + RING_STEP_DEG / 2, RING_STEP_DEG)).directions
        ring_th = np.radians([d.direction_deg for d in ring])
        ring_cp = np.array([d.limit_n for d in ring])
        ring_friction = np.array([d.friction_limit_n if d.binding == "friction" else np.nan for d in ring])
        top = max(top, 1.05 * float(np.max(ring_cp[np.isfinite(ring_cp)], initial=0.0)))
    for ax, e in zip(axes[0], errors, strict=True):
        for ctrl in result["controllers"]:
            r = [by[(ctrl, e, a)]["max_survived_n"] for a in angles]
            th = np.radians(angles + angles[:1])
            ax.plot(th, r + r[:1], marker="o", label=controller_label(ctrl))
        if limits is not None:
            ax.plot(ring_th, ring_cp, "k--", lw=1.2, label="capture-point limit (ankle strategy)")
            if np.any(np.isfinite(ring_friction)):
                ax.plot(ring_th, ring_friction, ":", color="tab:red", lw=1.5,
                        label=f"friction limit (μ = {limits.friction:g})")
        ax.set_title(f"stiffness error {100 * e:g} %", fontsize=10)
        ax.set_rlim(0, top)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 2 if len(errors) == 1 else 4),
               fontsize=8)
    fig.suptitle(f"{result['scenario']}: largest push survived (N) by direction", fontsize=11)
    fig.tight_layout(rect=(0, 0.04 + 0.05 * math.ceil(len(labels) / (2 if len(errors) == 1 else 4)), 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def heat_map(result: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    ctrls, errors, angles = result["controllers"], result["stiffness_errors"], result["directions_deg"]
    by = {(c["controller"], c["stiffness_error"], c["direction_deg"]): c for c in result["cells"]}
    limits = capture_limits_of(result)
    effective = ({a: d.effective_limit_n for a, d in limits.by_direction().items()}
                 if limits is not None else {})
    fig, axes = plt.subplots(1, len(ctrls), figsize=(4.2 * len(ctrls), 0.6 * len(errors) + 2.4),
                             squeeze=False, constrained_layout=True)
    for k, (ax, ctrl) in enumerate(zip(axes[0], ctrls, strict=True)):
        grid = np.array([[by[(ctrl, e, a)]["max_survived_n"] for a in angles] for e in errors])
        im = ax.imshow(grid, aspect="auto", origin="lower", vmin=0, vmax=result["max_push_n"], cmap="viridis")
        ax.set_xticks(range(len(angles)), [f"{a:g}" for a in angles], fontsize=8)
        ax.set_yticks(range(len(errors)), [f"{100 * e:g} %" for e in errors], fontsize=8)
        ax.set_xlabel("direction (deg)")
        if k == 0:
            ax.set_ylabel("stiffness error (model)")
        ax.set_title(controller_label(ctrl), fontsize=10)
        for i in range(len(errors)):
            for j, a in enumerate(angles):
                limit = effective.get(a)
                text = f"{grid[i, j]:g}"
                if limit and limit < math.inf:
                    text += f"\n{grid[i, j] / limit:.2f}"
                ax.text(j, i, text, ha="center", va="center", fontsize=7, color="w")
    fig.colorbar(im, ax=axes[0].tolist(), label="largest push survived (N)")
    if effective:
        fig.suptitle(f"{result['scenario']}: largest push survived (N) and, below it, its fraction of the "
                     "direction's capture-point limit", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
