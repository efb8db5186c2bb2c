"""``Converse``: a conversation that notices it is not heard (Nav2's RecoveryNode, for speech).

A person hears the robot only where it stands in front of her face, near enough and facing her.
Silence after a question (no reply within ``Ask``'s listen budget) means the robot is not where
she can hear it, not that she has nothing to say: asking again from the same place is the failure
seen on a round pillar (a woman who had answered from in front of her, asked twelve times from
0.6 m and 40-90 degrees to the side, then set aside). So on silence, unless it stands where
she has answered from before (then the place is not why: a reply lost, a pause, and it asks again
from there), the robot moves before it asks again (a ``reposition`` recovery): first back to where this person last answered (her
``HEARD_FROM`` records), else to the places the caller names (in front of her face, along its
normal and closer; then the other places in front of her), never to a place where she was just
not heard. Each move is bounded (a ``SimBudget``), the moves per conversation too; a move that
fails still asks again, from where the robot got to; once the moves are spent, silence re-asks
in place as before, and the re-asks stay bounded by the ``Ask``'s ``retries``, so repeated
silence ends in the caller's ``Attempts`` (retry later, set aside, given up) as any failure does.

::

    Converse "Propose, heard"
    ├── Ask "Propose"                     (who=woman): hands over on silence
    └── Within 40 s
        └── Reposition "Reposition for Propose"   to the first reachable place (an Approach)
"""

from __future__ import annotations

import logging

import math
from dataclasses import dataclass, replace
from typing import Callable, Iterator, Sequence

import py_trees

from behaviours import events, keys, recovery
from behaviours.budget import SimBudget
from behaviours.connect import Connected
from behaviours.greet import Ask, HeardAt, heard_from
from behaviours.motion import Approach, ApproachParams
from robot_api.geometry import wrap_angle

Access = py_trees.common.Access
Status = py_trees.common.Status

REPOSITIONS = 2  # moves per conversation (one run of a Converse) before silence re-asks in place
REPOSITION_BUDGET = 40.0  # s of simulated time for one move
#: m, rad: two poses closer than both are one place (an approach ends within 0.10 m and 8 degrees
#: of its goal: a move shorter than this is no move); the robot stands where a person was heard
#: from when it is this near a ``HeardAt`` pose of hers
SAME_PLACE = (0.15, math.radians(15))
HEARD_HERE = SAME_PLACE
#: m, rad: a move ends nearer its place than an approach's usual 0.10 m and 8 degrees (a place she
#: was heard from is worth more than a place near it)
PLACE_TOLERANCE = (0.06, math.radians(6))


@dataclass(frozen=True)
class Place:
    """A pose to talk from (map frame ``(x, y, yaw)``) and what it is, for the recovery's
    trigger ("in front of her face, 0.45 m")."""

    pose: tuple[float, float, float]
    what: str


def same_place(a, b, tol: tuple[float, float] = SAME_PLACE) -> bool:
    """Whether two poses ``(x, y, yaw)`` are one place: within ``tol`` (m, rad) in both."""
    return math.hypot(a[0] - b[0], a[1] - b[1]) < tol[0] and abs(wrap_angle(a[2] - b[2])) < tol[1]


def reposition_places(heard: Sequence[HeardAt], others: Sequence[Place], tried: Sequence,
                      *, who: str = "she") -> list[Place]:
    """Where to move to, best first: where ``who`` last answered (her ``HeardAt`` records, the
    latest first), then ``others`` in their order; none that is the same place as one ``tried``
    (where she was not heard, or moved to already) or as one before it in the list."""
    out: list[Place] = []
    mine = [Place(tuple(h.pose), f"where {who} last answered" if i == 0 else f"where {who} answered at {h.stamp:.0f} s")
            for i, h in enumerate(reversed(tuple(heard)))]
    for p in mine + list(others):
        if any(same_place(p.pose, q) for q in tried) or any(same_place(p.pose, o.pose) for o in out):
            continue
        out.append(p)
    return out


class Reposition(Approach):
    """An ``Approach`` (coarse) that ends within ``PLACE_TOLERANCE`` of its goal: the robot's
    ``behaviours.approach`` parameters otherwise."""

    def use_params(self, params, default) -> None:
        super().use_params(params, default)
        self.params = _tight(self.params)

    def take_params(self, robot_params) -> None:
        super().take_params(robot_params)
        self.params = _tight(self.params)


def _tight(p: ApproachParams) -> ApproachParams:
    return replace(p, coarse_xy_tolerance=min(p.coarse_xy_tolerance, PLACE_TOLERANCE[0]),
                   coarse_yaw_tolerance=min(p.coarse_yaw_tolerance, PLACE_TOLERANCE[1]))


class Converse(Connected, py_trees.composites.Composite):
    """Ask (an ``Ask`` with ``who``) where the person hears: on silence, move to another place
    (``reposition_places``) and ask again there.

    Ticks the ``Ask``; at a silence while its re-asks remain and moves are left, the robot not
    within ``HEARD_HERE`` of a place she was heard from, the ``Ask`` hands over and the robot
    approaches the first reachable place (a ``reposition`` recovery, trigger ``"<who> silent at (x, y): to where <who> last answered (x, y)"``), under a
    ``SimBudget`` of ``budget`` s; then the ``Ask`` resumes (a ``re_ask``, ``"silence"``), whether
    the move arrived or not. SUCCESS or FAILURE: the ``Ask``'s. Preempted, the move stops the base.

    Args:
        ask: the question; its ``who`` names the person.
        places: ``(bb, services) -> list[Place]``: where else to talk from, best first (the
            caller's geometry: in front of her face and closer, then other places in front of it),
            called with this node's client (its keys among ``extra_keys``).
        repositions: moves per run.
        budget: seconds (simulated) for one move.
        name: by default ``"<ask name>, heard"``.

    Blackboard:
        POSE [r], HEARD_FROM [r], ``extra_keys`` [r] (for ``ask.who`` and ``places``)

    Usage::

        Converse(Ask("Propose", "Will you marry Gargamel?", parse_yes_no, got, who=woman,
                     extra_keys=(keys.WOMAN,)),
                 places=lambda bb, services: [...], extra_keys=(keys.FACES, keys.WOMAN))
    """

    def __init__(self, ask: Ask, *, places: Callable, repositions: int = REPOSITIONS,
                 budget: float = REPOSITION_BUDGET, name: str | None = None, extra_keys: tuple[str, ...] = ()):
        if ask.who is None:
            raise ValueError(f"ask {ask.name!r}: expected an Ask with who=... (whom it talks to), got who=None")
        if repositions < 0:
            raise ValueError(f"repositions: expected >= 0, got {repositions}")
        self.ask = ask
        self.places_fn = places
        self.repositions = int(repositions)
        self.move = SimBudget(Reposition(f"Reposition for {ask.name}", self._goal), budget)
        super().__init__(name or f"{ask.name}, heard", children=[ask, self.move])
        ask.on_silence = self._may_move
        self.bb = self.attach_blackboard_client(name=self.name)
        for k in (keys.POSE, keys.HEARD_FROM, *extra_keys):
            self.bb.register_key(key=k, access=Access.READ)
        self.moves = 0
        self.tried: list[tuple[float, float, float]] = []  # where she was not heard, and moved to
        self._places: list[Place] = []

    def initialise(self) -> None:
        self.moves = 0
        self.tried = []
        self._places = []

    def _who(self) -> str:
        return str(self.ask.who(self.ask.bb))

    def _may_move(self) -> bool:
        """Asked by the ``Ask`` at a silence: whether to move (a move left, the robot not where
        she was heard from, and a place to go)."""
        if self.moves >= self.repositions:
            return False
        pose = self.bb.get(keys.POSE)
        who = self._who()
        heard = heard_from(self.bb, who)
        if pose is not None and any(same_place(pose, h.pose, HEARD_HERE) for h in heard):
            # she has answered from here: the place is not why she is silent (a reply lost, a
            # pause): ask again from here rather than walk away from a place she hears
            return False
        if pose is not None:
            self.tried.append(tuple(float(v) for v in pose))
        self._places = reposition_places(heard, self.places_fn(self.bb, self.services) or (), self.tried, who=who)
        return bool(self._places)

    def _goal(self, bb, services):
        return [p.pose for p in self._places]

    def _start_move(self) -> None:
        self.moves += 1
        now = self.robot.now()
        here, there = self.tried[-1] if self.tried else None, self._places[0]
        at = f" at ({here[0]:.2f}, {here[1]:.2f})" if here is not None else ""
        trigger = (f"{self._who()} silent{at}: to {there.what} ({there.pose[0]:.2f}, {there.pose[1]:.2f})"
                   f" for {self.ask.name}")
        recovery.record(self.bb, now, "reposition", trigger)
        events.log(self.bb, now, f"{self.ask.name}: not heard, moving ({trigger})", level=logging.WARNING)
        self.tried.append(there.pose)  # not moved to twice

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            for child in self.children:
                if child.status != Status.INVALID:
                    child.stop(Status.INVALID)
            self.current_child = self.ask
            self.initialise()
        while True:
            child = self.current_child
            for node in child.tick():
                yield node
            status = child.status
            if status == Status.RUNNING:
                self.status = Status.RUNNING
                self.feedback_message = child.feedback_message
                yield self
                return
            if child is self.ask:
                if status == Status.FAILURE and self.ask.not_heard:
                    self._start_move()
                    self.current_child = self.move
                    continue
                self.feedback_message = self.ask.feedback_message
                self.stop(status)
                yield self
                return
            # the move ended (arrived, no path, or out of time): ask again from where it is
            if status == Status.FAILURE:
                events.log(self.bb, self.robot.now(), f"{self.ask.name}: reposition failed "
                                                      f"({self.move.feedback_message}); asking from here", level=logging.WARNING)
            self.move.stop(Status.INVALID)
            self.ask.resume()
            self.current_child = self.ask
