"""``mission view``: a flight recording as one self-contained HTML page."""

from __future__ import annotations

from pathlib import Path

from mission.commands.common import EXIT_OK, InputError, check_output_file


def add_view_parser(sub) -> None:
    v = sub.add_parser("view", help="a flight recording as one self-contained web page",
                       description="Write one HTML file (no server, nothing fetched: script and data inlined) "
                                   "showing a flight recording: a time line over simulated time and, kept in step, "
                                   "the tree with each node's status, the map with the pose estimate, trail, plan, "
                                   "laser scan and objects (and the true pose, marked as such), the blackboard, "
                                   "the events and the transcript. Keys: left/right a tick, space plays.")
    v.add_argument("file", help="the recording (flight.mcap)")
    v.add_argument("-o", "--output", metavar="FILE", help="the page to write (default: view.html beside the recording)")
    v.set_defaults(func=cmd_view)


def cmd_view(args) -> int:
    from mission.flight.reading import RecordingError
    from mission.web.page import write_view

    src = Path(args.file)
    out = check_output_file("-o", args.output) if args.output is not None else src.with_name("view.html")
    if args.output is None and src.is_file():
        check_output_file("-o", str(out))
    try:
        figures = write_view(src, out)
    except RecordingError as exc:
        raise InputError(str(exc)) from None
    print(f"wrote {out} ({figures['bytes'] / 1e6:.1f} MB, {figures['ticks']} ticks, "
          f"{figures['sim_time_s']:.1f} s simulated)")
    return EXIT_OK
