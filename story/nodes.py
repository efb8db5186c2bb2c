"""The matchmaker's node library: every node type a mission file names, by concern.

- the mission's frame: ``MissionOver``, ``WhoIsWho``, ``TimeBudget``, ``NotLocalized``,
  ``GiveUpLocalizing``, ``GiveUp``, and the skills ``Sense``, ``Localize``, ``HookWatch``,
  ``Wander``;
- the people: ``TasteUnknown``/``TalkToGargamel``, ``TasteKnownNobodyChosen``/``ChooseWoman``,
  ``ColourUnknown``/``AskHerColour``, ``CannotCourtHer``/``NextCandidate``,
  ``ToBeApproved``/``GargamelsApproval``, ``RingInHand``/``ProposeToHer``,
  ``MissingFoundAgain``/``BackInTheStory``;
- the arm: ``CoinDue``/``TossTheCoin``, ``RingDue``/``PickTheRing``,
  ``SpareRingWithHome``/``HangTheRingBack``, ``WrongRingNoHome``/``DropTheRing``;
- the looks: ``OpenSighting``/``LookCloser``, ``SetAsideNotRelooked``/``LookAgain``;
- the steps inside the jobs' actions (``arm.STEPS``: ``RememberTheToss``, ``CoinDone``,
  ``RingDone``, ``RingHungBack``, ``HookFree``; ``looks.STEPS``: ``NearestSighting``, ``Looked``,
  ``ASetAsideTarget``);
- BT.CPP's control nodes (``story.btcpp``).

Conditions and story actions read and write the story's keys through declared ports
(``story.library``); a job's action (approach, talk, the arm) is still built in Python
(``StoryAttempts``/``Expanded``). ``library()`` is the parser's registry.
"""

from __future__ import annotations

import py_trees
from py_trees.ports import PortInformation

from behaviours import keys
from behaviours.arm import HookWatch as _HookWatch
from behaviours.localize import Localize as _Localize
from behaviours.nodes import pending, reconsider_all
from behaviours.params import BehaviourParams
from behaviours.sense import Sense as _Sense
from behaviours.wander import wander_subtree
from story import arm, btcpp, looks, people
from story.beliefs import COIN_JOB, PICK_JOB
from story.library import Expanded, StoryAction, StoryAttempts, StoryCondition

Status = py_trees.common.Status
K = keys

#: the keys ``beliefs.courtable`` reads (her ring and her well known)
COURT = (K.RINGS, K.DROPPED, K.RING, K.CYLINDERS, K.COIN, K.COINED)
#: the keys the reasons of a failed story read (``people.give_up_reason``, ``budget_reason``)
REASONS = (K.WOMAN, K.FAVOURITE, K.PREFS, K.FACES, K.GARGAMEL, K.ATTEMPTS, K.REJECTED, K.RECOVERIES,
           K.EXPLORE_PASS, K.EXPLORED)


# ------------------------------------------------------------------ the frame


class MissionOver(StoryCondition):
    DESCRIPTION = "the story has an outcome"
    READS = (K.OUTCOME,)

    @staticmethod
    def test(bb) -> bool:
        return bb.get(K.OUTCOME) is not None


class WhoIsWho(StoryAction):
    DESCRIPTION = "reads the gallery once: who is Gargamel (by role); always FAILURE"
    WRITES = (K.GARGAMEL,)

    def update(self) -> Status:
        if self.bb.get(K.GARGAMEL) is None:
            names = [g.name for g in self.robot.gallery() if g.role == "gargamel"]
            self.bb.set(K.GARGAMEL, names[0] if names else "gargamel")
            self.feedback_message = f"gargamel is {self.bb.get(K.GARGAMEL)}"
        return Status.FAILURE


class TimeBudget(StoryAction):
    """SUCCESS (after recording the failure) once the mission's simulated time is past the
    budget; FAILURE before that, so the selector goes on to the jobs. The reason says what the
    robot was at (``people.budget_reason``)."""

    DESCRIPTION = "past the budget (s of simulated time): the story fails, naming what the robot was at"
    PARAMS = {"budget": PortInformation(float, required=False, default_value=900.0,
                                        description="simulated seconds from the first tick")}
    READS = REASONS
    WRITES = (K.OUTCOME, K.DEADLINE)

    def __init__(self, name: str | None = None, *, behaviour_class_name: str | None = None):
        super().__init__(name, behaviour_class_name=behaviour_class_name)
        self.budget: float | None = None  # from the port at the first tick
        self._t0 = None

    def update(self) -> Status:
        now = self.robot.now()
        if self.budget is None:
            self.budget = float(self.get_input("budget"))
        if self._t0 is None:
            self._t0 = now
            self.bb.set(K.DEADLINE, now + self.budget)  # the exploration weighs its tours against it
        if now - self._t0 <= self.budget:
            self.feedback_message = f"{now - self._t0:.0f} of {self.budget:.0f} s"
            return Status.FAILURE
        people.fail(self.bb, self.robot, people.budget_reason(self.bb))
        return Status.SUCCESS


class NotLocalized(StoryCondition):
    DESCRIPTION = "the particle filter has not converged (or lost the map)"
    READS = (K.LOCALIZED,)

    @staticmethod
    def test(bb) -> bool:
        return not bb.get(K.LOCALIZED)


class GiveUpLocalizing(StoryAction):
    DESCRIPTION = "the story fails: could not localize (the previous sibling's message says what was tried)"
    WRITES = (K.OUTCOME,)

    def act(self, bb, robot):
        siblings = self.parent.children if self.parent is not None else [self]
        before = siblings[siblings.index(self) - 1] if siblings.index(self) > 0 else self
        people.fail(bb, robot, f"could not localize ({before.feedback_message})")


class GiveUp(StoryAction):
    """Explored, and no job applies: the story cannot go on. Not while a job waits to try again;
    and a target set aside is taken up again first (nothing else is left to try), then a second
    tour; only then the story fails with the reason."""

    DESCRIPTION = "nothing left to try: set-aside targets again, a second tour, else the story fails with the reason"
    READS = (*REASONS, K.OUTCOME)
    WRITES = (K.ATTEMPTS, K.EXPLORE_PASS, K.EXPLORE_TOUR, K.EXPLORE_INDEX, K.EXPLORED, K.OUTCOME)

    def act(self, bb, robot):
        if pending(bb, robot.now()):
            return False
        if reconsider_all(bb, robot, "nothing else left to try"):
            return False
        if people.second_pass(bb, robot):
            return False
        people.fail(bb, robot, people.give_up_reason(bb, robot))


class Sense(Expanded):
    DESCRIPTION = "sensing: odometry and scans -> pose; RGB-D pairs -> detections -> tracked objects; always SUCCESS"
    DEFAULT_NAME = "Sense"

    def build(self, name):
        return _Sense(name)


class Localize(Expanded):
    DESCRIPTION = "spin until the particle filter converges; spaced retries, the later ones from the whole free space"
    DEFAULT_NAME = "Localize"

    def build(self, name):
        return _Localize(name, None, default=BehaviourParams().localize)


class HookWatch(Expanded):
    DESCRIPTION = "the hook's load went while carrying a ring: the ring is lost (SUCCESS once, recorded)"
    DEFAULT_NAME = "Ring still on the hook?"

    def build(self, name):
        return _HookWatch(name)


class Wander(Expanded):
    DESCRIPTION = "the exploration tour: the next point, a look around there (resumable; a point not reached is skipped)"
    DEFAULT_NAME = "Wander"

    def build(self, name):
        return wander_subtree(name)


# ------------------------------------------------------------------ the people


class TasteUnknown(StoryCondition):
    DESCRIPTION = "Gargamel seen, his taste not known"
    READS = (K.PREFS, K.FACES, K.GARGAMEL)
    test = staticmethod(people.taste_unknown)


class TalkToGargamel(StoryAttempts):
    DESCRIPTION = "go to Gargamel, ask the hair length and colour he likes (each heard twice)"
    JOB = "Talk to Gargamel"
    parts = staticmethod(people.ask_gargamel_parts)


class TasteKnownNobodyChosen(StoryCondition):
    DESCRIPTION = "his taste known, nobody chosen"
    READS = (K.PREFS, K.WOMAN)
    test = staticmethod(people.taste_known_nobody_chosen)


class ChooseWoman(StoryAction):
    DESCRIPTION = "the nearest woman of his taste not yet out of the story; FAILURE when none is known"
    READS = (K.PREFS, K.POSE, K.FACES, K.REJECTED)
    WRITES = (K.WOMAN,)
    act = staticmethod(people.choose_woman)


class ColourUnknown(StoryCondition):
    DESCRIPTION = "a woman chosen, her face known, her favourite colour not"
    READS = (K.WOMAN, K.FAVOURITE, K.FACES)
    test = staticmethod(people.colour_unknown)


class AskHerColour(StoryAttempts):
    DESCRIPTION = "go to her, ask her favourite colour (heard twice); she is out when it cannot be asked"
    JOB = "Ask her favourite colour"
    parts = staticmethod(people.ask_colour_parts)


class CannotCourtHer(StoryCondition):
    DESCRIPTION = "explored, and no ring or no well of her colour"
    READS = (K.WOMAN, K.FAVOURITE, K.EXPLORED, *COURT)
    test = staticmethod(people.cannot_court)


class NextCandidate(StoryAction):
    DESCRIPTION = "she is out: no ring or no well of her colour (or her ring fell off the hook)"
    READS = (K.FAVOURITE, *COURT, K.RECOVERIES)
    WRITES = people.REJECT_WRITES
    act = staticmethod(people.next_candidate)


class ToBeApproved(StoryCondition):
    DESCRIPTION = "her ring and her well known, Gargamel's face known, not approved yet"
    READS = (K.WOMAN, K.FAVOURITE, *COURT, K.APPROVED, K.FACES, K.GARGAMEL)
    test = staticmethod(people.to_be_approved)


class GargamelsApproval(StoryAttempts):
    DESCRIPTION = "back to Gargamel, show her picture, ask whether he likes her (heard twice)"
    JOB = "Gargamel's approval"
    parts = staticmethod(people.approval_parts)


class RingInHand(StoryCondition):
    DESCRIPTION = "approved, and her ring on the hook"
    READS = (K.WOMAN, K.FAVOURITE, K.APPROVED, K.RING)
    test = staticmethod(people.ring_in_hand)


class ProposeToHer(StoryAttempts):
    DESCRIPTION = "go to her with the ring, ask her to marry Gargamel (heard twice)"
    JOB = "Propose"
    parts = staticmethod(people.propose_parts)


class MissingFoundAgain(StoryCondition):
    DESCRIPTION = "a woman out for a ring or well never seen, both known now"
    READS = (K.REJECTED, K.FAVOURITE, *COURT)

    @staticmethod
    def test(bb) -> bool:
        return bool(people.back(bb))


class BackInTheStory(StoryAction):
    DESCRIPTION = "the women whose missing ring or well was found are back in the story"
    READS = (K.FAVOURITE, *COURT)
    WRITES = (K.REJECTED,)
    act = staticmethod(people.back_in_the_story)


# ------------------------------------------------------------------ the arm


class CoinDue(StoryCondition):
    DESCRIPTION = "approved, no coin in her well yet, the hook free, her well and her ring known"
    READS = (K.WOMAN, K.FAVOURITE, K.APPROVED, *COURT)
    test = staticmethod(arm.coin_due)


class TossTheCoin(StoryAttempts):
    DESCRIPTION = "stow, go beside her well, toss a coin, look at the floor around it (a coin beside it: again)"
    JOB = COIN_JOB
    parts = staticmethod(arm.coin_parts)


class RingDue(StoryCondition):
    DESCRIPTION = "approved, a coin in her well, her ring known and not on the hook"
    READS = (K.WOMAN, K.FAVOURITE, K.APPROVED, *COURT)
    test = staticmethod(arm.ring_due)


class PickTheRing(StoryAttempts):
    DESCRIPTION = "stow, a close look at her ring, the pick pose, the pick (a miss: the tine shifted)"
    JOB = PICK_JOB
    parts = staticmethod(arm.ring_parts)


class SpareRingWithHome(StoryCondition):
    DESCRIPTION = "a ring on the hook the woman courted does not want, its peg known"
    READS = (K.RING, K.WOMAN, K.FAVOURITE, K.RING_HOME)
    test = staticmethod(arm.spare_ring_with_home)


class HangTheRingBack(StoryAttempts):
    DESCRIPTION = "the ring back on the peg it was taken from, for a later woman"
    JOB = "Hang the ring back"
    parts = staticmethod(arm.hang_back_parts)


class WrongRingNoHome(StoryCondition):
    DESCRIPTION = "a wrong ring on the hook, her ring and well known, its peg unknown (or it would not hang back)"
    READS = (K.WOMAN, K.FAVOURITE, K.APPROVED, K.RING_HOME, *COURT)
    test = staticmethod(arm.wrong_ring_no_home)


class DropTheRing(StoryAttempts):
    DESCRIPTION = "drop the wrong ring on the floor, so the hook is free for hers"
    JOB = "Drop the ring"
    parts = staticmethod(arm.drop_ring_parts)


# ------------------------------------------------------------------ the looks


class OpenSighting(StoryCondition):
    DESCRIPTION = "something seen but not confirmed (or a face not named, or misnamed)"
    READS = (K.CHECKED, K.FACES, K.SIGHTINGS)
    test = staticmethod(looks.any_open_sighting)


class LookCloser(StoryAttempts):
    DESCRIPTION = "the nearest open sighting: go in front of it, look at it, still"
    JOB = looks.LOOK_JOB
    parts = staticmethod(looks.look_closer_parts)


class SetAsideNotRelooked(StoryCondition):
    DESCRIPTION = "a target set aside, not looked at again in this round"
    READS = (K.ATTEMPTS,)
    test = staticmethod(looks.any_relook)


class LookAgain(Expanded):
    DESCRIPTION = "the nearest set-aside target: go in front of it and look at it again (best effort)"
    DEFAULT_NAME = "Look again"

    def build(self, name):
        return looks.look_again_subtree(name)


#: every node type of the story, by tag
STORY_NODES: dict[str, type] = {c.__name__: c for c in (
    MissionOver, WhoIsWho, TimeBudget, NotLocalized, GiveUpLocalizing, GiveUp, Sense, Localize, HookWatch, Wander,
    TasteUnknown, TalkToGargamel, TasteKnownNobodyChosen, ChooseWoman, ColourUnknown, AskHerColour, CannotCourtHer,
    NextCandidate, ToBeApproved, GargamelsApproval, RingInHand, ProposeToHer, MissingFoundAgain, BackInTheStory,
    CoinDue, TossTheCoin, RingDue, PickTheRing, SpareRingWithHome, HangTheRingBack, WrongRingNoHome, DropTheRing,
    OpenSighting, LookCloser, SetAsideNotRelooked, LookAgain, *arm.STEPS, *looks.STEPS)}


def library() -> dict[str, type]:
    """The parser's registry: BT.CPP's control nodes and the story's node types, by tag."""
    return {**btcpp.CONTROL_NODES, **STORY_NODES}
