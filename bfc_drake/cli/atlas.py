"""`bfc-drake atlas`: the largest push survived per direction, controller and model error
(`bfc_drake.batch.atlas`); `--render` writes an atlas's report and plots again."""

from pathlib import Path

from bfc_drake.cli.common import (
    EXIT_INTERNAL,
    EXIT_OK,
    exists,
    interrupted,
    prepare_out_dir,
    resolve_scenario_path,
)


def cmd_atlas(args) -> int:
    from bfc_drake.batch import atlas
    from bfc_drake.batch import commands as bc
    from bfc_drake.config.errors import ScenarioError

    if getattr(args, "render", None) is not None:
        return render(args)
    path = resolve_scenario_path(args.scenario or "scenarios/a_two_feet_push.yaml")
    args.label = str(path)
    bc.check_batch_options(args)
    bc.check_atlas_options(args)
    if not exists(path, file=True):
        raise ScenarioError(f"{args.label}: file not found")
    if args.controllers is None:  # every controller that has a scenario
        controllers = atlas.default_controllers(path)
    else:
        controllers = [c.strip() for c in args.controllers.split(",")]
    atlas.controller_scenarios(path, controllers, args.set, args.label)  # --controllers, --set: exit 2
    if args.max_push is not None and args.max_push < args.resolution:
        raise ScenarioError(f"{args.label}: field '--max-push': below --resolution ({args.resolution:g})")
    plan = atlas.plan_atlas(path, controllers, args.directions, args.stiffness_errors, args.resolution,
                            args.max_push, args.duration, args.set, args.label)
    longest = max((atlas.probe_dir(Path("."), c, e, a, 1.0).parent for c, e, a in plan.cells),
                  key=lambda p: len(str(p)))
    out = prepare_out_dir(args, Path("runs") / f"atlas_{plan.first.name}",
                          below=[*bc.run_entries(f"{longest.as_posix()}/{bc.LONGEST_MAGNITUDE}N"),
                                 *bc.ATLAS_FILES])
    with bc.start_cluster(args) as cluster:
        # At most `steps` probes per cell, the first of every cell submitted first.
        probes = [(plan.variants[(c, e)], None, False) for _ in range(plan.steps) for c, e, _ in plan.cells]
        _, estimate = bc.state_plan("bfc-drake atlas", probes, cluster, at_most=True)
        result = atlas.atlas(path, out, cluster, controllers, args.directions, args.stiffness_errors,
                             args.resolution, args.max_push, args.duration, args.criterion, args.set,
                             args.timeout, command=bc.command_line(), label=args.label, plan=plan,
                             resume=bool(args.resume))
    print((out / "atlas.md").read_text(), flush=True)
    print(f"atlas: {out / 'atlas.json'}", flush=True)
    bc.state_outcome(args.label, estimate)  # an atlas's estimate is its bound
    code = interrupted("the atlas of the finished probes is written")
    if code is not None:
        return code
    return EXIT_INTERNAL if any(c["error"] for c in result["cells"]) else EXIT_OK


def render(args) -> int:
    """`--render ATLAS_JSON`: atlas.md and the plots again (`atlas.render_atlas`), into --out or
    the json's folder; a missing file or not an atlas: exit 2, one line naming the file."""
    from bfc_drake.batch import atlas
    from bfc_drake.batch import commands as bc

    path = Path(args.render)
    args.label = str(path)
    bc.check_render_options(args)
    atlas.read_atlas(path)  # exit 2 before any folder is made
    out = prepare_out_dir(args, path.parent, below=bc.ATLAS_FILES)
    atlas.render_atlas(path, out)
    print((out / "atlas.md").read_text(), flush=True)
    print(f"atlas: {out / 'atlas.json'}", flush=True)
    return EXIT_OK
