"""The mission tree: ``create_root()``.

::

    Matchmaker (Parallel: sensing and jobs side by side)
    ├── Sense (Sequence)            Pose from scans: odometry, scans -> particle filter -> pose;
    │                               Objects from RGB-D: pairs -> detectors -> tracked objects
    └── Priorities (Selector, reactive: re-decided every tick)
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

The tree renders without a simulator (``mission tree``, ``py-trees-render mission.tree.create_root``);
``setup(robot=..., services=...)`` connects it to a robot.
"""

from __future__ import annotations

import py_trees

from behaviours import keys
from behaviours.connect import Connected
from behaviours.arm import HookWatch
from behaviours.localize import Localize, LocalizeParams
from behaviours.params import BehaviourParams
from behaviours.sense import Sense
from behaviours.wander import wander_subtree
from behaviours.nodes import Decide, Guard, pending, reconsider_all
from story import arm as arm_jobs, looks as look_jobs, people as story

Access = py_trees.common.Access
Status = py_trees.common.Status


class TimeBudget(Connected, py_trees.behaviour.Behaviour):
    """SUCCESS (after recording the failure) once the mission's simulated time is past the
    budget; FAILURE before that, so the selector goes on to the jobs. The reason says what the
    robot was at (``story.budget_reason``: during the second search, what it searched for and
    each woman's case).

    Blackboard:
        OUTCOME [w], DEADLINE [w] (at the first tick); WOMAN, FAVOURITE, PREFS, FACES, GARGAMEL, ATTEMPTS, REJECTED, RECOVERIES,
        EXPLORE_PASS, EXPLORED [r] (for the reason)
    """

    def __init__(self, name: str = "Time budget", budget: float = 900.0):
        super().__init__(name)
        self.budget = budget
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(key=keys.OUTCOME, access=Access.WRITE)
        self.bb.register_key(key=keys.DEADLINE, access=Access.WRITE)
        for k in (keys.WOMAN, keys.FAVOURITE, keys.PREFS, keys.FACES, keys.GARGAMEL, keys.ATTEMPTS, keys.REJECTED,
                  keys.RECOVERIES, keys.EXPLORE_PASS, keys.EXPLORED):
            self.bb.register_key(key=k, access=Access.READ)
        self._t0 = None

    def update(self) -> Status:
        now = self.robot.now()
        if self._t0 is None:
            self._t0 = now
            self.bb.set(keys.DEADLINE, now + self.budget)  # the exploration weighs its tours against it
        if now - self._t0 <= self.budget:
            self.feedback_message = f"{now - self._t0:.0f} of {self.budget:.0f} s"
            return Status.FAILURE
        story.fail(self.bb, self.robot, story.budget_reason(self.bb))
        return Status.SUCCESS


def localize_job(params: LocalizeParams | None = None) -> py_trees.behaviour.Behaviour:
    """Localize first, and again whenever Sense finds that the scans no longer match the map: spin
    until the filter converges. An attempt that does not converge is retried a few seconds later,
    the robot standing still meanwhile (a lower job would drive on a wrong pose), the later
    attempts from particles over the whole free space; only when every attempt failed does the
    mission fail, the reason naming what was tried. ``params``: fixed parameters; without, the
    mission's (``behaviours.params.BehaviourParams().localize``: up to 4 spins) until setup
    brings the robot's."""
    def not_localized(bb):
        return not bb.get(keys.LOCALIZED)

    localize = Localize("Localize", params, default=BehaviourParams().localize)

    def give_up(bb, robot):
        story.fail(bb, robot, f"could not localize ({localize.feedback_message})")

    return py_trees.composites.Sequence("Localize first", memory=False, children=[
        Guard("Not localized?", not_localized),
        py_trees.composites.Selector("Localize or give up", memory=False, children=[
            localize, Decide("Give up localizing", give_up, writes=story.FAIL_WRITES)]),
    ])


def give_up_job() -> py_trees.behaviour.Behaviour:
    """Explored, and no job applies: the story cannot go on. Not while a job waits to try again;
    and a target set aside is taken up again first (nothing else is left to try)."""
    def give_up(bb, robot):
        if pending(bb, robot.now()):
            return False
        if reconsider_all(bb, robot, "nothing else left to try"):
            return False
        if story.second_pass(bb, robot):
            return False
        story.fail(bb, robot, story.give_up_reason(bb, robot))
    return Decide("Give up", give_up, writes=(keys.ATTEMPTS, *story.SECOND_PASS_WRITES, *story.FAIL_WRITES))


def create_root(time_budget: float = 900.0) -> py_trees.behaviour.Behaviour:
    """The whole mission tree (no robot needed to build or render it)."""
    priorities = py_trees.composites.Selector("Priorities", memory=False, children=[
        Guard("Mission over?", lambda bb: bb.get(keys.OUTCOME) is not None),
        story.WhoIsWho(),
        TimeBudget(budget=time_budget),
        HookWatch(),
        localize_job(),
        story.propose_job(),
        arm_jobs.hang_back_job(),
        arm_jobs.drop_ring_job(),
        arm_jobs.ring_job(),
        arm_jobs.coin_job(),
        story.approval_job(),
        story.found_again_job(),
        story.infeasible_job(),
        story.ask_colour_job(),
        story.choose_woman_job(),
        story.ask_gargamel_job(),
        look_jobs.look_closer_job(),
        look_jobs.look_again_job(),
        wander_subtree(),
        give_up_job(),
    ])
    return py_trees.composites.Parallel(
        "Matchmaker", policy=py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=False),
        children=[Sense(), priorities])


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
