"""``mission replay``, ``mission diff``, ``mission why``: a flight recording read back."""

from __future__ import annotations

import json
import sys

from mission.commands.common import EXIT_FAILURE, EXIT_OK, InputError


def add_parsers(sub) -> None:
    r = sub.add_parser("replay", help="the tree as it was at a moment of a recorded mission",
                       description="Read a flight recording (flight.mcap from `mission run --report DIR`) and print "
                                   "the tree as it was at a tick or a time: each node with its status and message as "
                                   "it was last ticked (before a composite that ended invalidated it), the "
                                   "blackboard's values and the last events.")
    r.add_argument("file", help="the recording (flight.mcap)")
    at = r.add_mutually_exclusive_group()
    at.add_argument("--at", type=float, metavar="T", help="simulated time in seconds (default: the last tick)")
    at.add_argument("--tick", type=int, metavar="N", help="tick number (0 is the first)")
    r.add_argument("--format", choices=("ascii", "json"), default="ascii", help="output format (default ascii)")
    r.add_argument("--follow", action="store_true", help="print each tick's status changes up to that moment")
    r.add_argument("--rerun", action="store_true",
                   help="run the tree and the robot-side services again from the recorded inputs (no simulator) and "
                        "check tick by tick that they decide the same; exit 1 at the first difference, naming it")
    r.set_defaults(func=cmd_replay)

    d = sub.add_parser("diff", help="the first tick where two recordings differ",
                       description="Compare two flight recordings tick by tick on the robot-side channels (each "
                                   "node's status and message, blackboard writes, velocity and arm commands, "
                                   "speech) and name the first difference with the events around it. Exit 0 when "
                                   "they are identical, 1 when they differ, 2 on bad input.")
    d.add_argument("a", help="first recording")
    d.add_argument("b", help="second recording")
    d.add_argument("--json", action="store_true", help="print the result as JSON (identical, ticks, the first "
                                                       "difference and the events around it)")
    d.set_defaults(func=cmd_diff)

    w = sub.add_parser("why", help="why a recorded mission ended as it did",
                       description="For a failure: the job that ended it, each woman's case, the attempts with their "
                                   "reasons, the recoveries tried and the last status changes; for a success: the "
                                   "story's steps and their times.")
    w.add_argument("file", help="the recording (flight.mcap)")
    w.add_argument("--json", action="store_true", help="print JSON")
    w.set_defaults(func=cmd_why)


def _load(path: str, *, inputs: bool = False):
    from mission.flight.reading import Recording, RecordingError

    try:
        return Recording(path, inputs=inputs)
    except RecordingError as exc:
        raise InputError(str(exc)) from None


def _tick_of(rec, args) -> int:
    last = len(rec.ticks) - 1
    if args.tick is not None:
        if not 0 <= args.tick <= last:
            raise InputError(f"--tick {args.tick}: expected 0 to {last} (the recording has {last + 1} ticks)")
        return args.tick
    if args.at is not None:
        if not rec.times[0] <= args.at <= rec.times[-1] + 1e-9:
            raise InputError(f"--at {args.at:g}: expected a time from {rec.times[0]:g} to {rec.times[-1]:g} s")
        return rec.tick_at(args.at)
    return last


def _short(v, n: int = 100) -> str:
    text = json.dumps(v, separators=(",", ":"))
    return text if len(text) <= n else text[:n - 3] + "..."


def cmd_rerun(args) -> int:
    from mission.flight.rerun import rerun

    if args.at is not None or args.tick is not None or args.follow or args.format != "ascii":
        raise InputError("--rerun: alone (not with --at, --tick, --follow or --format)")
    from mission.logs import progress

    rec = _load(args.file, inputs=True)
    mission = rec.meta.get("mission")
    if mission is not None:  # the mission file the recording names: there, and good, before the rerun starts
        from mission.commands.nodes import load_mission_arg

        try:
            load_mission_arg(mission)
        except InputError as exc:
            raise InputError(f"{args.file}: its mission file: {exc}") from None
    with progress("rerun: ticks", len(rec.ticks)) as bar:
        res = rerun(rec, progress=(lambda i, n: bar.update(completed=i + 1)) if bar.shown else None)
    d = res["divergence"]
    if d is None:
        print(f"rerun: the same decisions at every one of {res['ticks']} ticks (no simulator); "
              f"outcome {res['outcome']}")
        return EXIT_OK
    print(f"rerun: first difference at tick {d['tick']} ({d['time']:.1f} s): {d['what']}")
    return EXIT_FAILURE


def cmd_replay(args) -> int:
    if args.rerun:
        return cmd_rerun(args)
    rec = _load(args.file)
    tick = _tick_of(rec, args)
    statuses = rec.statuses_at(tick)
    t = rec.times[tick]
    board = rec.blackboard_at(tick)
    events = rec.events_until(t)[-8:]
    if args.format == "json":
        nodes = [{"id": n["id"], "name": n["name"], "type": n["type"], "parent": n["parent"],
                  "status": statuses.get(n["id"], ("-", "", None))[0], "message": statuses.get(n["id"], ("-", "", None))[1],
                  "last_ticked": statuses.get(n["id"], ("-", "", None))[2]} for n in rec.nodes]
        json.dump({"tick": tick, "time": t, "nodes": nodes, "blackboard": board,
                   "events": [[round(et, 2), e] for et, e in events]}, sys.stdout, indent=1)
        print()
        return EXIT_OK
    if args.follow:
        names = {n["id"]: n["name"] for n in rec.nodes}
        for m in rec.ticks[:tick + 1]:
            ticked = {i: (s, msg) for i, s, msg in m["ticked"]}
            ch = [f"{names[i]}: {ticked[i][0]}" + (f" ({ticked[i][1]})" if ticked[i][1] else "")
                  for i in m["changed"] if i in ticked]
            if ch:
                print(f"tick {m['tick']} ({m['time']:.1f} s): " + "; ".join(ch))
        return EXIT_OK
    print(f"tick {tick} of {len(rec.ticks) - 1}, {t:.1f} s simulated")
    mark = {"SUCCESS": "+", "FAILURE": "x", "RUNNING": "*", "INVALID": "-"}

    def show(i: int, depth: int) -> None:
        n = rec.nodes[i]
        st = statuses.get(i)
        if st is None:
            line = f"{'    ' * depth}[ ] {n['name']}"
        else:
            status, message, when = st
            age = "" if when == tick else f" (tick {when})"
            line = f"{'    ' * depth}[{mark.get(status, '?')}] {n['name']}: {status}{age}" + (f" - {message}" if message else "")
        print(line)
        for c in n["children"]:
            show(c, depth + 1)

    show(0, 0)
    print("\nblackboard:")
    for k in sorted(board):
        print(f"  {k:<24} {_short(board[k])}")
    print("\nlast events:")
    for et, e in events:
        print(f"  {et:7.1f} s  {e}")
    return EXIT_OK


def first_difference(a, b) -> dict | None:
    """The first tick where two recordings differ on the robot-side channels, or None."""
    def by_tick(rec, topic):
        out: dict[int, list] = {}
        for m in rec.messages[topic]:
            out.setdefault(m.get("tick", -1), []).append({k: v for k, v in m.items() if k not in ("tick", "time")})
        return out

    names = {n["id"]: n["name"] for n in a.nodes}
    if [(n["name"], n["type"]) for n in a.nodes] != [(n["name"], n["type"]) for n in b.nodes]:
        return {"tick": 0, "time": 0.0, "what": "the trees differ in structure"}
    side = {topic: (by_tick(a, topic), by_tick(b, topic)) for topic in ("/cmd_vel", "/arm")}
    n = min(len(a.ticks), len(b.ticks))
    for i in range(n):
        ta, tb = a.ticks[i], b.ticks[i]
        if ta["ticked"] != tb["ticked"]:
            for x, y in zip(ta["ticked"] + [None] * len(tb["ticked"]), tb["ticked"] + [None] * len(ta["ticked"])):
                if x != y:
                    node = names.get((x or y)[0], "?")
                    return {"tick": i, "time": ta["time"], "what": f"node {node!r}: {_node(x)} / {_node(y)}"}
        wa = [{k: v for k, v in w.items() if k != "tick"} for w in a.writes[i]]
        wb = [{k: v for k, v in w.items() if k != "tick"} for w in b.writes[i]]
        if wa != wb:
            for x, y in zip(wa + [None] * len(wb), wb + [None] * len(wa)):
                if x != y:
                    key = (x or y)["key"]
                    return {"tick": i, "time": ta["time"],
                            "what": f"blackboard {key}: {_write(x)} / {_write(y)}"}
        for topic, (ma, mb) in side.items():
            if ma.get(i) != mb.get(i):
                return {"tick": i, "time": ta["time"], "what": f"{topic}: {_short(ma.get(i))} / {_short(mb.get(i))}"}
    if len(a.ticks) != len(b.ticks):
        return {"tick": n, "time": (a.ticks if len(a.ticks) > n else b.ticks)[n]["time"],
                "what": f"one recording ends at tick {n - 1}: {len(a.ticks)} / {len(b.ticks)} ticks"}
    return None


def _node(x) -> str:
    return "not ticked" if x is None else f"{x[1]}" + (f" ({x[2]})" if x[2] else "")


def _write(w) -> str:
    if w is None:
        return "no write"
    return f"by {w['writer']}: " + ("same value" if w.get("same") else _short(w.get("value"), 70))


def cmd_diff(args) -> int:
    a, b = _load(args.a), _load(args.b)
    d = first_difference(a, b)
    if getattr(args, "json", False):
        import json

        around = {} if d is None else {
            label: [[t, e] for t, e in rec.events_until(d["time"] + 5.0) if t >= d["time"] - 10.0][-6:]
            for label, rec in (("a", a), ("b", b))}
        print(json.dumps({"identical": d is None, "ticks": [len(a.ticks), len(b.ticks)], "first_difference": d,
                          "events_around": around}, indent=2, default=str))
        return EXIT_OK if d is None else EXIT_FAILURE
    if d is None:
        print(f"identical on the robot-side channels: {len(a.ticks)} ticks")
        return EXIT_OK
    print(f"first difference at tick {d['tick']} ({d['time']:.1f} s): {d['what']}")
    for label, rec in (("A", a), ("B", b)):
        around = [(t, e) for t, e in rec.events_until(d["time"] + 5.0) if t >= d["time"] - 10.0]
        if around:
            print(f"events around it in {label}:")
            for t, e in around[-6:]:
                print(f"  {t:7.1f} s  {e}")
    return EXIT_FAILURE


def why_of(rec) -> dict:
    from behaviours import keys
    from mission.flight.why import StepTracker, explain

    steps = StepTracker()
    values: dict = {}
    for ws, m in zip(rec.writes, rec.ticks):
        for w in ws:
            if not w.get("same"):
                values[w["key"]] = w.get("value")
        steps.update(m["time"], values)
    out = rec.outcome()
    outcome, ended_by, at = (out[1], out[2], out[0]) if out else (("failure", "the recording ends without an outcome"),
                                                                 None, rec.times[-1])
    counts: dict[str, int] = {}
    for r in rec.messages["/recoveries"]:
        counts[r["kind"]] = counts.get(r["kind"], 0) + 1
    why = explain(outcome, rejected=values.get(keys.REJECTED) or {}, attempts=values.get(keys.ATTEMPTS) or {},
                  recoveries=dict(sorted(counts.items())), steps=steps.steps, ended_by=ended_by, at=at)
    names = {n["id"]: n["name"] for n in rec.nodes}
    changes, last = [], {}
    for m in rec.ticks:  # the last nodes that went to FAILURE (from another status), with their messages
        for i, status, message in m["ticked"]:
            if status == "FAILURE" and last.get(i) not in (None, "FAILURE") and message:
                changes.append(f"{m['time']:7.1f} s  {names[i]}: FAILURE ({message})")
            last[i] = status
    why["last_changes"] = changes[-8:]
    return why


def cmd_why(args) -> int:
    from mission.flight.why import render

    why = why_of(_load(args.file))
    if args.json:
        json.dump(why, sys.stdout, indent=1)
        print()
    else:
        sys.stdout.write(render(why))
    return EXIT_OK
