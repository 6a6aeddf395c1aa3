"""`bfc-drake robots`: the robot presets a scenario's `robot:` block can name, each with its
model, mass, joints and contacts, read from the model itself (its plant, parsed as a run
parses it)."""

from bfc_drake.cli.common import EXIT_OK


def robot_summary(name: str) -> dict:
    """Preset `name`'s model URL, its mass (kg), actuated joints and degrees of freedom,
    and its contacts (name, kind, link, face size), from its controller plant; for a preset
    whose model's package is not installed, its model URL and `not_installed` (why)."""
    from bfc_drake.robot.presets import load_preset
    from bfc_drake.robot.record import ModelPackageNotInstalled

    robot = load_preset(name)
    try:
        plant = robot.make_controller_plant()
    except ModelPackageNotInstalled as e:
        return {"preset": name, "model": robot.model_url, "not_installed": str(e)}
    mass = plant.CalcTotalMass(plant.CreateDefaultContext())
    return {"preset": name, "model": robot.model_url, "mass_kg": float(mass),
            "actuated_joints": int(plant.num_actuators()), "positions": int(plant.num_positions()),
            "velocities": int(plant.num_velocities()),
            "contacts": [{"name": c.name, "kind": c.kind, "body": c.body, "size_m": list(c.size)}
                         for c in robot.contacts.values()]}


def summary_lines(summary: dict) -> list[str]:
    if "not_installed" in summary:
        return [f"{summary['preset']}: {summary['model']}", f"  not installed: {summary['not_installed']}"]
    contacts = ", ".join(f"{c['name']} ({c['kind']} {c['size_m'][0]:g} x {c['size_m'][1]:g} m on {c['body']})"
                         for c in summary["contacts"])
    return [f"{summary['preset']}: {summary['model']}",
            f"  {summary['mass_kg']:.1f} kg, {summary['actuated_joints']} actuated joints, "
            f"{summary['positions']} positions / {summary['velocities']} velocities",
            f"  contacts: {contacts}"]


def cmd_robots(args) -> int:
    import json

    from bfc_drake.robot.presets import preset_names

    summaries = [robot_summary(name) for name in preset_names()]
    if args.json:
        print(json.dumps(summaries, indent=2), flush=True)
        return EXIT_OK
    for s in summaries:
        print("\n".join(summary_lines(s)), flush=True)
    print("a scenario names one in its robot: block, e.g. robot: {preset: humanoid}", flush=True)
    return EXIT_OK
