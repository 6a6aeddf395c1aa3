"""The claims of the paper's §V, each with an explicit criterion on our runs' metrics.

A claim is one sentence of §V (quoted), the runs it is judged on and a criterion: a
function of a run's metrics (and of a few quantities from its log, `RunFacts`) that
returns our number as text and whether the claim holds. A claim about "our controller"
is judged on the paper's BFC and on each of its variants by the same criterion
(`PAPER_CONTROLLERS`: the regulated, the constrained and the MPC BFC); a claim about the
feet-damping baseline on the baseline. The verdict is never written by hand: it is
"reproduces" when the criterion holds, "does not reproduce" when it does not, and "not
measured" when a run it needs is missing or did not run (a task that raised, timed out
or lost its worker). A controller the batch has no run of for a claim (the constrained
BFC on the stiffness variants, say) is not judged: its cell is "–" and the row says why
(`not_judged`).

The thresholds are the module's constants below; `docs/results/reproduce.md` and the report
print them with each claim.
"""

import dataclasses as dc

import numpy as np

REPRODUCES, DOES_NOT, NOT_MEASURED = "reproduces", "does not reproduce", "not measured"

FRICTION_RATIO_PAPER_A = 0.176  # §V.A: "does not exceed 0.176"
TABLE_II = {  # §V.B, Table II: max |friction ratio| per contact
    "b": {"RF": 0.31, "LF": 0.354, "RH": 0.372, "LH": 0.355},
    "c": {"RF": 0.278, "LF": 0.193, "RH": 0.361, "LH": 0.359},
}
TABLE_II_RELATIVE_TOLERANCE = 0.25  # ours within ±25 % of the paper's value, every contact
SLIP_FINAL_MAX_M = 1e-3  # "no slippage": no contact slid (ratio ≥ 0.99 μ) and < 1 mm final slip
STRUGGLE_BEFORE_PUSH_M = 0.010  # "struggling even before any perturbation": CoM error ≥ 10 mm
COP_FLUCTUATION_RATIO = 1.0  # "large fluctuations in the foot CoP": its std above the BFC's

# The judged controllers (run keys, the names of `compare.CONTROLLERS`); `CONTROLLERS` is
# the report's column order.
BFC, REGULATED, CONSTRAINED, MPC, BASELINE = "bfc", "regulated", "constrained", "mpc", "feet_damping"
CONTROLLERS = (BFC, REGULATED, CONSTRAINED, MPC, BASELINE)
PAPER_CONTROLLERS = (BFC, REGULATED, CONSTRAINED, MPC)  # "our controller": the BFC and its variants


class Missing(Exception):
    """A run the criterion needs is not there (`key`: its (experiment, controller)), or a
    quantity of it is unknown (`key` None)."""

    def __init__(self, what: str, key: tuple[str, str] | None = None):
        super().__init__(what)
        self.key = key


@dc.dataclass
class RunFacts:
    """One run's metrics and the few log quantities the criteria need."""

    metrics: dict
    com_error_max_before_push_m: float | None = None  # before the first push starts
    com_error_x_rms_after_push_m: float | None = None  # from the last push's end to the end
    cop_x_std_m: dict = dc.field(default_factory=dict)  # per contact, after the first push starts

    @property
    def stood_up(self) -> bool:
        """Simulated to the end without a fall (contacts lost or sliding are other claims)."""
        m = self.metrics
        return bool(not m.get("fell") and not m.get("error") and not m.get("timed_out")
                    and not m.get("interrupted") and m.get("completed"))

    def contacts(self) -> dict:
        return self.metrics.get("contacts") or {}


def facts_from_log(metrics: dict, log, pushes) -> RunFacts:
    """RunFacts of a run from its metrics and its log (`numpy.load` of log.npz, or a dict)."""
    facts = RunFacts(metrics)
    if log is None or len(log["t"]) == 0:
        return facts
    t = np.asarray(log["t"])
    err = np.linalg.norm(np.asarray(log["com_error"]), axis=1)
    ex = np.asarray(log["com_error"])[:, 0]
    if pushes:
        first = min(p.start for p in pushes)
        last_end = max(p.start + p.duration for p in pushes)
        before = t < first
        if np.any(before):
            facts.com_error_max_before_push_m = float(err[before].max())
        after = t >= last_end
        if np.any(after):
            facts.com_error_x_rms_after_push_m = float(np.sqrt(np.mean(ex[after] ** 2)))
        since = t >= first
    else:
        since = np.ones_like(t, dtype=bool)
    cop = np.asarray(log["cop"])
    for k, name in enumerate(np.asarray(log["contact_names"]).tolist()):
        x = cop[since, k, 0]
        x = x[np.isfinite(x)]
        if len(x):
            facts.cop_x_std_m[name] = float(np.std(x))
    return facts


def _mm(x) -> str:
    return "n/a" if x is None else f"{1000 * x:.1f} mm"


def _run(runs, experiment, controller) -> RunFacts:
    facts = runs.get((experiment, controller))
    if facts is None:
        raise Missing(f"{experiment}/{controller}", (experiment, controller))
    return facts


def _stands(runs, controller, experiments):
    texts, ok = [], True
    for e in experiments:
        f = _run(runs, e, controller)
        m = f.metrics
        if f.stood_up:
            texts.append(f"({e}) no fall in {m.get('duration_s', 0):.2f} s (verdict {m.get('verdict')})")
        else:
            why = (f"fell at {m['fall_time_s']:.2f} s" if m.get("fell") and m.get("fall_time_s") is not None
                   else m.get("verdict", "did not run"))
            texts.append(f"({e}) {why}")
            ok = False
    return "; ".join(texts), ok


def _falls(runs, controller, experiments, or_lost_contact=False):
    texts, ok = [], True
    for e in experiments:
        m = _run(runs, e, controller).metrics
        lost = [n for n, c in (m.get("contacts") or {}).items() if c.get("lost_contact")]
        if m.get("fell"):
            texts.append(f"({e}) fell at {m['fall_time_s']:.2f} s")
        elif or_lost_contact and lost:
            texts.append(f"({e}) lost contact {','.join(lost)}")
        else:
            texts.append(f"({e}) did not fall ({m.get('verdict')})")
            ok = False
    return "; ".join(texts), ok


def _cop_inside(runs, controller, experiments):
    texts, ok = [], True
    for e in experiments:
        contacts = _run(runs, e, controller).contacts()
        margins = {n: c.get("cop_margin_min_m") for n, c in contacts.items()}
        if any(v is None for v in margins.values()) or not margins:
            raise Missing(f"{e}/{controller}: CoP margin")
        texts.append(f"({e}) min margin " + ", ".join(f"{n} {_mm(v)}" for n, v in margins.items()))
        ok &= all(v >= 0 for v in margins.values())
    return "; ".join(texts), ok


def _no_slip(runs, controller, experiments):
    texts, ok = [], True
    for e in experiments:
        contacts = _run(runs, e, controller).contacts()
        slid = [n for n, c in contacts.items() if c.get("slid")]
        final = {n: c.get("slip_final_m") or 0.0 for n, c in contacts.items()}
        worst = max(final, key=final.get)
        texts.append(f"({e}) slid: {','.join(slid) or 'none'}, final slip max {worst} {_mm(final[worst])}")
        ok &= not slid and final[worst] < SLIP_FINAL_MAX_M
    return "; ".join(texts), ok


def _friction_a(runs, controller):
    contacts = _run(runs, "a", controller).contacts()
    ratios = {n: c.get("friction_ratio_max") for n, c in contacts.items()}
    if any(v is None for v in ratios.values()):
        raise Missing("a: friction ratio")
    return (", ".join(f"{n} {v:.3f}" for n, v in ratios.items()),
            max(ratios.values()) <= FRICTION_RATIO_PAPER_A)


def table_ii_rows(runs, controllers=CONTROLLERS) -> list[dict]:
    """Table II beside ours: one row per scenario and contact."""
    rows = []
    for e, paper in TABLE_II.items():
        for contact, value in paper.items():
            row = {"scenario": e, "contact": contact, "paper": value}
            for c in controllers:
                f = runs.get((e, c))
                ours = (f.contacts().get(contact) or {}).get("friction_ratio_max") if f else None
                row[c] = ours
                row[f"{c}_within"] = (None if ours is None else
                                      abs(ours - value) <= TABLE_II_RELATIVE_TOLERANCE * value)
            rows.append(row)
    return rows


def _table_ii(runs, controller):
    for e in TABLE_II:
        _run(runs, e, controller)  # a missing run: not measured, or not judged
    texts, ok = [], True
    for row in table_ii_rows(runs, (controller,)):
        if row[controller] is None:
            raise Missing(f"{row['scenario']}/{controller}")
        texts.append(f"({row['scenario']}) {row['contact']} {row[controller]:.3g}/{row['paper']:.3g}")
        ok &= row[f"{controller}_within"]
    return "; ".join(texts), ok


def _min_com_error(runs, controller):
    ours = _run(runs, "a", controller).metrics.get("com_error_max_m")
    base = _run(runs, "a", BASELINE).metrics.get("com_error_max_m")
    if ours is None or base is None:
        raise Missing("a: CoM error")
    return f"max CoM error {_mm(ours)} against the baseline's {_mm(base)}", ours < base


def _baseline_cop_fluctuates(runs, controller):
    soft = _run(runs, "a", BASELINE).cop_x_std_m.get("RF")
    bfc = _run(runs, "a", BFC).cop_x_std_m.get("RF")
    rigid = _run(runs, "a_rigid", BASELINE).cop_x_std_m.get("RF")
    if None in (soft, bfc, rigid):
        raise Missing("a: CoP logs")
    ok = soft > COP_FLUCTUATION_RATIO * bfc and soft > rigid
    return (f"RF CoP x std {_mm(soft)} (soft) against the BFC's {_mm(bfc)} and its own "
            f"{_mm(rigid)} on near-rigid pads", ok)


def _variants_worse(runs, controller):
    variants = {e: _run(runs, e, controller) for e in ("a_k50", "a_k70")}  # first: a run not planned
    base = _run(runs, "a", controller)
    texts, ok = [], True
    for e, f in variants.items():
        for what, get in (("final", lambda g: g.metrics.get("com_error_final_m")),
                          ("RMS after push", lambda g: g.com_error_x_rms_after_push_m)):
            v, v0 = get(f), get(base)
            if v is None or v0 is None:
                raise Missing(f"{e}: {what}")
            texts.append(f"({e}) {what} {_mm(v)} vs {_mm(v0)}")
            ok &= v > v0
    return "; ".join(texts), ok


def _struggles_before_push(runs, controller):
    texts, ok = [], True
    for e in ("b", "c"):
        v = _run(runs, e, controller).com_error_max_before_push_m
        if v is None:
            raise Missing(f"{e}: log before the push")
        ours = _run(runs, e, BFC).com_error_max_before_push_m
        texts.append(f"({e}) {_mm(v)} (BFC {_mm(ours)})")
        ok &= v >= STRUGGLE_BEFORE_PUSH_M
    return "; ".join(texts), ok


@dc.dataclass(frozen=True)
class Claim:
    """One sentence of §V and how it is judged.

    `judged`: the controllers whose runs are judged (the paper's claims about "our
    controller" on `PAPER_CONTROLLERS`, the claims about the baseline on the baseline).
    """

    id: str
    section: str
    quote: str
    criterion: str
    judged: tuple[str, ...]
    evaluate: object  # (runs, controller) -> (text, bool)


CLAIMS = (
    Claim("A1", "V.A, Fig. 3", "Our proposed controller manages to keep the robot's balance",
          "(a) runs to its end without a fall", PAPER_CONTROLLERS,
          lambda r, c: _stands(r, c, ("a",))),
    Claim("A2", "V.A, Fig. 3", "the feet damping controller struggles until the robot falls down",
          "the baseline falls in (a)", (BASELINE,), lambda r, c: _falls(r, c, ("a",))),
    Claim("A3", "V.A, Fig. 4", "The feet damping controller struggles to generate the proper forces in "
          "the non-rigid environment, which explains the large fluctuations in the foot CoP",
          "the baseline's RF CoP x std (from the push on) in (a) above the BFC's and above its own on "
          "the near-rigid pads", (BASELINE,), _baseline_cop_fluctuates),
    Claim("A4", "V.A, Fig. 3", "our proposed controller manages to minimize the error of the CoM",
          "max CoM error in (a) below the baseline's", PAPER_CONTROLLERS, _min_com_error),
    Claim("A5", "V.A, Fig. 4", "and to keep the CoP of each foot within its support zone",
          "min CoP margin ≥ 0 for each foot in (a)", PAPER_CONTROLLERS,
          lambda r, c: _cop_inside(r, c, ("a",))),
    Claim("A6", "V.A", "The maximum value of the friction ratio at the feet does not exceed 0.176",
          f"max friction ratio of each foot in (a) ≤ {FRICTION_RATIO_PAPER_A}", PAPER_CONTROLLERS,
          _friction_a),
    Claim("A7", "V.A", "and no slippage occurs",
          f"in (a) no contact slid (ratio ≥ 0.99 μ while loaded) and every final slip < "
          f"{1000 * SLIP_FINAL_MAX_M:g} mm", PAPER_CONTROLLERS, lambda r, c: _no_slip(r, c, ("a",))),
    Claim("A8", "V.A, Fig. 5", "the controller is still able to maintain the robot's balance",
          "the −50 % and −70 % stiffness variants of (a) run to their end without a fall", PAPER_CONTROLLERS,
          lambda r, c: _stands(r, c, ("a_k50", "a_k70"))),
    Claim("A9", "V.A, Fig. 5", "Despite stronger oscillations of the CoM and a bigger steady-state error",
          "the −50 % and −70 % variants' final CoM error and CoM x RMS after the push both above (a)'s",
          PAPER_CONTROLLERS, _variants_worse),
    Claim("B1", "V.B, Fig. 6", "the proposed controller is able to maintain the balance of the robot",
          "(b) and (c) run to their end without a fall", PAPER_CONTROLLERS,
          lambda r, c: _stands(r, c, ("b", "c"))),
    Claim("B2", "V.B, Figs. 7-8", "maintaining the CoP in its support zone",
          "min CoP margin ≥ 0 for every contact in (b) and (c)", PAPER_CONTROLLERS,
          lambda r, c: _cop_inside(r, c, ("b", "c"))),
    Claim("B3", "V.B", "No slippage of contacts occurred",
          f"in (b) and (c) no contact slid and every final slip < {1000 * SLIP_FINAL_MAX_M:g} mm",
          PAPER_CONTROLLERS, lambda r, c: _no_slip(r, c, ("b", "c"))),
    Claim("B4", "V.B, Table II", "the maximum value of the friction ratio at each contact in each "
          "scenario is given in Table II",
          f"every contact's max friction ratio in (b) and (c) within "
          f"±{100 * TABLE_II_RELATIVE_TOLERANCE:g} % "
          "of Table II (ours/paper)", PAPER_CONTROLLERS, _table_ii),
    Claim("B5", "V.B", "the robot was already struggling to generate the contact forces through the QP "
          "even before any perturbation",
          f"the baseline's CoM error before the first push ≥ {1000 * STRUGGLE_BEFORE_PUSH_M:g} mm in (b) "
          "and (c)", (BASELINE,), _struggles_before_push),
    Claim("B6", "V.B", "Therefore, the contacts broke quickly and the robot fell",
          "the baseline falls or loses a contact in (b) and (c)", (BASELINE,),
          lambda r, c: _falls(r, c, ("b", "c"), or_lost_contact=True)),
)


def evaluate_claims(runs: dict, planned=None) -> list[dict]:
    """Every claim judged on `runs` ({(experiment, controller): RunFacts}, the runs that ran).

    `planned`: the (experiment, controller) keys of the batch (default: those of
    `runs`). A controller is judged on a claim only if every run the claim needs was
    planned (the constrained BFC has no −50 % run, say); a planned run that did not run
    makes it "not measured". Each row: the claim's fields; per judged controller,
    `{value, verdict}` (`judged`); per controller of the claim with no planned run for
    it, which run is not planned (`not_judged`: the report's "–"). A controller with no
    planned run at all (`reproduce --controllers`) is in neither.
    """
    planned = set(runs) if planned is None else set(planned)
    in_plan = {controller for _, controller in planned}
    rows = []
    for claim in CLAIMS:
        judged, not_judged = {}, {}
        for controller in claim.judged:
            try:
                value, holds = claim.evaluate(runs, controller)
                judged[controller] = {"value": value, "verdict": REPRODUCES if holds else DOES_NOT}
            except Missing as e:
                if e.key is None or e.key in planned:
                    judged[controller] = {"value": f"not measured: {e}", "verdict": NOT_MEASURED}
                elif controller in in_plan:  # that experiment has no run of it: not judged
                    not_judged[controller] = f"no {e.key[1]} run of ({e.key[0]}) in the batch"
        rows.append({"id": claim.id, "section": claim.section, "quote": claim.quote,
                     "criterion": claim.criterion, "judged": judged, "not_judged": not_judged})
    return rows
