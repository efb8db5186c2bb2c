"""Why a mission ended as it did: for a failure the job that ended it, each woman's case, the
attempts with their reasons and the recoveries tried; for a success the story's steps and their
times. Built from the blackboard (``report.json``'s ``why``) or from a recording (``mission why``)."""

from __future__ import annotations

from behaviours import keys

#: The story keys whose changes are the story's steps.
STEP_KEYS = (keys.PREFS, keys.WOMAN, keys.FAVOURITE, keys.APPROVED, keys.COIN, keys.RING, keys.REJECTED, keys.OUTCOME)


def step_texts(before: dict, after: dict) -> list[str]:
    """The story steps between two views of the story keys (key -> value)."""
    out = []
    b, a = before.get(keys.PREFS), after.get(keys.PREFS)
    if a != b and a is not None and None not in tuple(a):
        out.append(f"gargamel likes {a[0]}, {a[1]} hair")
    if after.get(keys.WOMAN) != before.get(keys.WOMAN) and after.get(keys.WOMAN):
        out.append(f"courting {after[keys.WOMAN]}")
    fb, fa = before.get(keys.FAVOURITE) or {}, after.get(keys.FAVOURITE) or {}
    for name, colour in fa.items():
        if fb.get(name) != colour:
            out.append(f"{name}'s favourite colour: {colour}")
    if after.get(keys.APPROVED) != before.get(keys.APPROVED) and after.get(keys.APPROVED):
        out.append(f"gargamel approves of {after[keys.APPROVED]}")
    if after.get(keys.COIN) != before.get(keys.COIN) and after.get(keys.COIN):
        out.append(f"a coin in the {after[keys.COIN]} well")
    if after.get(keys.RING) != before.get(keys.RING):
        out.append(f"the {after[keys.RING]} ring on the hook" if after.get(keys.RING) else "the hook is free")
    rb, ra = before.get(keys.REJECTED) or {}, after.get(keys.REJECTED) or {}
    for name, reason in ra.items():
        if rb.get(name) != reason:
            out.append(f"{name} is out: {reason}")
    if after.get(keys.OUTCOME) != before.get(keys.OUTCOME) and after.get(keys.OUTCOME):
        kind, reason = after[keys.OUTCOME]
        out.append(f"mission {'succeeded' if kind == 'success' else 'failed'}: {reason}")
    return out


class StepTracker:
    """Follows the story keys tick by tick and keeps each step with its time."""

    def __init__(self):
        self.last: dict = {}
        self.steps: list[tuple[float, str]] = []

    def update(self, t: float, values: dict) -> None:
        now = {k: values.get(k) for k in STEP_KEYS}
        if now != self.last:
            self.steps += [(round(t, 2), s) for s in step_texts(self.last, now)]
            self.last = {k: _frozen(v) for k, v in now.items()}


def _frozen(v):
    return dict(v) if isinstance(v, dict) else v


def explain(outcome, *, rejected: dict, attempts: dict, recoveries: dict, steps: list, ended_by: str | None = None,
            at: float | None = None) -> dict:
    """The ``why`` of a mission (JSON-ready)."""
    kind, reason = (outcome or ("failure", "no outcome"))[:2]
    tried = []
    for k, e in (attempts or {}).items():
        job, _, target = k.partition("|")
        tried.append({"job": job, "target": target, "failures": e.get("total", e.get("failures", 0)),
                      "rounds": e.get("rounds", 0), "set_aside": bool(e.get("aside")), "reasons": list(e.get("reasons", []))})
    return {"outcome": kind, "reason": reason, "ended_by": ended_by, "at": at,
            "women": dict(rejected or {}), "attempts": tried, "recoveries": dict(recoveries or {}),
            "steps": [[t, s] for t, s in steps]}


def render(why: dict) -> str:
    """``mission why``'s text."""
    lines = [f"{why['outcome']}: {why['reason']}" + (f" (at {why['at']:.1f} s" if why.get("at") is not None else "")
             + (f", by {why['ended_by']!r})" if why.get("ended_by") else ")" if why.get("at") is not None else "")]
    if why["outcome"] != "success" or why["women"]:
        if why["women"]:
            lines.append("each woman's case:")
            lines += [f"  {n}: {r}" for n, r in why["women"].items()]
        if why["attempts"]:
            lines.append("attempts:")
            for a in why["attempts"]:
                reasons = "; ".join(a["reasons"][-3:]) or "-"
                lines.append(f"  {a['job']} for {a['target']}: {a['failures']} failures, round {a['rounds']}"
                             + (", set aside" if a["set_aside"] else "") + f" ({reasons})")
        if why["recoveries"]:
            lines.append("recoveries: " + ", ".join(f"{k} x{n}" for k, n in why["recoveries"].items()))
    if why["steps"]:
        lines.append("the story's steps:")
        lines += [f"  {t:7.1f} s  {s}" for t, s in why["steps"]]
    if why.get("last_changes"):
        lines.append("last status changes:")
        lines += [f"  {c}" for c in why["last_changes"]]
    return "\n".join(lines) + "\n"
