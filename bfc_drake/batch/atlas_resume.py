"""`bfc-drake atlas --resume`: the probes an earlier atlas ran in the same folder, reused.

An atlas's bisections are deterministic: from the same plan, every cell asks for the same
magnitudes in the same order until a result differs. So an atlas that was interrupted,
timed out or lost its workers can be continued by replaying each cell's bisection on the
probes it finished: a probe is reused when its folder (`atlas.probe_dir`) holds the run of
exactly this probe, its `scenario.yaml` equal to the probe's scenario to the byte (the
controller, the model error, the push, every `--set`), and a `metrics.json` of a run that
completed (not interrupted, timed out or in error). The first magnitude without such a
folder is where the cell's search goes on; the probes after it, if any, are run again.
"""

import json
from pathlib import Path

UNFINISHED_VERDICTS = ("error", "interrupted", "timed_out")


def finished_probe_verdict(folder: Path, scenario_yaml: str) -> str | None:
    """The verdict of the run in `folder` if it is the finished run of `scenario_yaml`, else None."""
    folder = Path(folder)
    try:
        if (folder / "scenario.yaml").read_text() != scenario_yaml:
            return None
        metrics = json.loads((folder / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(metrics, dict) or not metrics.get("completed"):
        return None
    if metrics.get("interrupted") or metrics.get("timed_out") or metrics.get("error"):
        return None
    verdict = metrics.get("verdict")
    if not isinstance(verdict, str) or verdict in UNFINISHED_VERDICTS:
        return None
    return verdict


def replay_finished_probes(bisections: dict, probe, survives) -> int:
    """Advance each cell's `PushBisection` over the probes already run; the number reused.

    `probe(key, magnitude) -> (folder, scenario_yaml)` gives a probe's folder and scenario;
    `survives(verdict) -> bool` the criterion.
    """
    reused = 0
    for key, b in bisections.items():
        while True:
            m = b.next_magnitude()
            if m is None:
                break
            verdict = finished_probe_verdict(*probe(key, m))
            if verdict is None:
                break
            b.record(m, survives(verdict), verdict)
            reused += 1
    return reused
