"""The mission tree: ``create_root()``, from a mission file (``missions/matchmaker.xml`` by default).

::

    Matchmaker (ReactiveParallel: sensing and jobs side by side)
    ├── Sense (Sequence)            Pose from scans: odometry, scans -> particle filter -> pose;
    │                               Objects from RGB-D: pairs -> detectors -> tracked objects
    └── Priorities (ReactiveFallback: re-decided every tick)
        ├── Mission over?           the story has an outcome
        ├── Time budget             past the budget: failure "time budget exceeded (what it was at)"
        ├── Ring still on the hook? the hook's load went while carrying: the ring is lost
        ├── Localize                spin until the particle filter converges (first of all)
        ├── Propose                 ring in hand: ask her
        ├── Hang the old ring back  the ring on the hook is not the next woman's colour: back on
        │                           its peg once her colour is known, for a later woman
        ├── Drop the old ring       one that would not hang back, once the hook is needed: the floor
        ├── Get the ring            coin in her well: fine approach, pick her ring
        ├── Toss a coin             Gargamel approved her, her ring known: fine approach, coin into her well
        ├── Gargamel approves?      her colour, ring and well known: show him her picture, ask
        ├── Cannot court her        explored, but no ring or no well of her colour (until then the
        │                           exploration below searches for them)
        ├── Learn her colour        she is chosen: approach, ask
        ├── Choose a woman          his taste known: the nearest matching woman not yet out
        ├── Learn his taste         Gargamel seen: approach, ask hair length and colour
        ├── Check a sighting        something seen but not confirmed: look at it from the front
        ├── Look again              a target set aside (its step failed): fresh detections of it
        ├── Wander                  exploration points in order (the fallback; resumable)
        └── Give up                 explored and stuck: failure with the reason

The file is BehaviorTree.CPP v4 XML, read by py_trees' own parser with the node library
(``story.nodes.library()``, checked first: ``story.treefile``). The tree renders without a
simulator (``mission tree``, ``py-trees-render mission.tree.create_root``);
``setup(robot=..., services=...)`` connects it to a robot.
"""

from __future__ import annotations

from pathlib import Path

import py_trees

import missions
from behaviours import keys
from behaviours.localize import Localize, LocalizeParams
from behaviours.params import BehaviourParams
from story import btcpp, treefile
from story.nodes import GiveUpLocalizing, NotLocalized, TimeBudget, library

__all__ = ["create_root", "init_blackboard", "localize_job", "mission_file", "tree_dot", "TimeBudget", "MISSIONS"]

Access = py_trees.common.Access
Status = py_trees.common.Status

#: where the mission files are (``mission run --mission NAME`` is ``MISSIONS / NAME.xml``)
MISSIONS = Path(missions.__file__).resolve().parent  # a package: its files are installed with it
DEFAULT_MISSION = "matchmaker"


def mission_file(mission: str | Path | None = None) -> Path:
    """The file of ``mission``: a path to an XML file, or the name of one in ``MISSIONS``
    (default: the matchmaker)."""
    if mission is None:
        mission = DEFAULT_MISSION
    p = Path(mission)
    if p.suffix.lower() == ".xml" or p.parent != Path("."):
        return p
    return MISSIONS / f"{mission}.xml"


def create_root(time_budget: float = 900.0, mission: str | Path | None = None) -> py_trees.behaviour.Behaviour:
    """The whole mission tree from its file (no robot needed to build or render it); the main
    tree's ``time_budget`` port is the world's budget. Raises ``story.treefile.TreeFileError``."""
    return treefile.load(mission_file(mission), library(), inputs={"time_budget": repr(float(time_budget))})


def localize_job(params: LocalizeParams | None = None) -> py_trees.behaviour.Behaviour:
    """The matchmaker's localize job built in Python with fixed ``params`` (a test of its
    retries): the same nodes as the file's "Localize first"."""
    return btcpp.ReactiveSequence("Localize first", children=[
        NotLocalized.create("Not localized?"),
        btcpp.ReactiveFallback("Localize or give up", children=[
            Localize("Localize", params, default=BehaviourParams().localize), GiveUpLocalizing.create("Give up localizing")]),
    ])


def init_blackboard() -> None:
    """A fresh blackboard for one mission (py_trees' blackboard is global)."""
    py_trees.blackboard.Blackboard.clear()
    writer = py_trees.blackboard.Client(name="mission")
    for k, v in keys.defaults().items():
        writer.register_key(key=k, access=Access.WRITE)
        writer.set(k, v)


#: the graph's name in the dot text of the tree (py_trees' own is "pastafarianism")
DOT_GRAPH_NAME = "gargamel_mission"


def tree_dot(root: py_trees.behaviour.Behaviour, *, with_blackboard_variables: bool = False) -> str:
    """The tree as graphviz dot text (``mission tree --format dot``, a report's tree.dot), in a
    graph named DOT_GRAPH_NAME."""
    graph = py_trees.display.dot_tree(root, with_blackboard_variables=with_blackboard_variables)
    graph.set_name(DOT_GRAPH_NAME)
    return graph.to_string()
