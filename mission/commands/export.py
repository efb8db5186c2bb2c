"""``mission export``: a flight recording in another tool's format (a ROS 2 bag)."""

from __future__ import annotations

from mission.commands.common import EXIT_OK, InputError


def add_export_parser(sub) -> None:
    e = sub.add_parser("export", help="a flight recording as a ROS 2 bag (ros2 bag play, rviz, Nav2's BT log tools)",
                       description="Write the robot side of a flight recording as a ROS 2 bag (rosbag2: MCAP storage "
                                   "and metadata.yaml, ROS 2 Jazzy message definitions, CDR): /scan, /odom, /tf, "
                                   "/tf_static, /map, /pose, /cmd_vel, /plan, /objects, /rosout, /behavior_tree_log, "
                                   "/clock and the ground truth on /truth/... (README: ROS 2 bags). No ROS needed.")
    e.add_argument("file", help="the recording (flight.mcap)")
    e.add_argument("--rosbag2", metavar="DIR", required=True,
                   help="the bag's directory (new, or empty); written beside it and renamed into place")
    e.set_defaults(func=cmd_export)


def cmd_export(args) -> int:
    counts = export_bag(args.file, args.rosbag2)
    print(f"wrote {args.rosbag2} (ROS 2 bag, {sum(counts.values())} messages on {sum(1 for c in counts.values() if c)} "
          f"topics)")
    return EXIT_OK


def check_bag_arg(arg: str, option: str = "--rosbag2"):
    """A ``--rosbag2 DIR`` argument checked before a mission runs (exit 2, nothing written)."""
    from mission.flight.rosbag2 import ExportError, check_bag_dir

    try:
        return check_bag_dir(option, arg)
    except ExportError as exc:
        raise InputError(str(exc)) from None


def export_bag(recording, out, option: str = "--rosbag2") -> dict[str, int]:
    try:
        from mission.flight.rosbag2 import ExportError, export_rosbag2
    except ImportError as exc:  # pragma: no cover - rosbags is a dependency
        raise InputError(f"{option}: needs the rosbags package ({exc})") from None
    try:
        return export_rosbag2(recording, out, option=option)
    except ExportError as exc:
        raise InputError(str(exc)) from None
