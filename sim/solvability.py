"""Does a world's story have a solution? Solved from the world's ground truth.

The story (MISSION.md, section 1): Gargamel names the hair he likes; the robot courts a woman whose
hair matches; her favourite colour must have a ring and a well in the arena; Gargamel must approve
her; she must be willing. ``check_story`` walks the women through these steps in the order the
robot meets them (hair, then the colour's ring and well, then Gargamel's approval, then the
proposal) and records, for each woman who cannot be married, the first step that fails.

Objects the robot cannot reach (``mission.reachability``, which ``mission world check`` and the
generator's ``accept`` hook run, since sim may not import the robot's costmap and goals) come in
as ``unreachable`` and count as absent.

This is simulator-side code: it reads ground truth (favourite colours, willingness, approvals) and
is used by ``mission world check``, the world generator and the scoring, never by the robot.
"""

from __future__ import annotations

from dataclasses import dataclass

# Reasons, per woman (the first failing step of the story, in story order).
HAIR_MISMATCH = "hair does not match"
NOT_APPROVED = "not approved by gargamel"
REFUSES = "refuses"


def no_ring_reason(colour: str) -> str:
    return f"no ring of colour {colour} in the arena"


def no_well_reason(colour: str) -> str:
    return f"no well of colour {colour} in the arena"


def no_reachable_ring_reason(colour: str, why: list[str]) -> str:
    return f"no reachable ring of colour {colour} ({'; '.join(why)})"


def no_reachable_well_reason(colour: str, why: list[str]) -> str:
    return f"no reachable well of colour {colour} ({'; '.join(why)})"


_MISSING = ("no ring", "no well", "no reachable ring", "no reachable well")


# Overall reasons when the story has no solution (the mission's failure reasons).
NO_WOMAN = "no woman in the arena"
NO_WILLING_WOMAN = "no willing woman"
NO_APPROVED_WOMAN = "gargamel approves none of the matching women"


def no_match_reason(prefers: tuple[str, str]) -> str:
    return f"no woman matches gargamel's preference ({prefers[0]}, {prefers[1]} hair)"


@dataclass(frozen=True)
class WomanCheck:
    """One woman's part in the story (ground truth)."""

    name: str
    hair: tuple[str, str] | None  # (length, colour)
    favourite_colour: str | None
    matches: bool  # her hair is what gargamel prefers
    approved: bool  # gargamel says yes to her picture
    willing: bool  # she says yes to the proposal
    has_ring: bool  # a ring of her favourite colour is in the arena
    has_well: bool  # a well (cylinder) of her favourite colour is in the arena
    reasons: tuple[str, ...]  # every failing step, in story order; empty when she is a solution
    reachable: bool = True  # the robot can reach a pose in front of her face (``unreachable``)

    @property
    def ok(self) -> bool:
        return not self.reasons

    @property
    def reason(self) -> str | None:
        """The first step of the story that fails for her (None when she is a solution)."""
        return self.reasons[0] if self.reasons else None

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "hair": None if self.hair is None else {"length": self.hair[0], "colour": self.hair[1]},
            "favourite_colour": self.favourite_colour,
            "matches": self.matches,
            "approved": self.approved,
            "willing": self.willing,
            "has_ring": self.has_ring,
            "has_well": self.has_well,
            "reachable": self.reachable,
            "ok": self.ok,
            "reason": self.reason,
            "reasons": list(self.reasons),
        }


@dataclass(frozen=True)
class StoryCheck:
    """Whether the story of a world has a solution, which, and why not for everyone else.

    Attributes:
        solvable: at least one woman for whom the whole story succeeds.
        solutions: names of those women, in the world file's order.
        reason: the overall failure reason when unsolvable (for example ``"no willing woman"`` or
            ``"no ring of colour green in the arena"``), None when solvable.
        reasons: ``(name, reason)`` for each woman who cannot be married (her first failing step).
        prefers: gargamel's ``(hair_length, hair_colour)``.
        approves: gargamel's approves list, or None (he approves every matching woman).
        women: the per-woman details, in the world file's order.
    """

    solvable: bool
    solutions: tuple[str, ...]
    reason: str | None
    reasons: tuple[tuple[str, str], ...]
    prefers: tuple[str, str]
    approves: tuple[str, ...] | None
    women: tuple[WomanCheck, ...]

    def woman(self, name: str) -> WomanCheck:
        return next(w for w in self.women if w.name == name)

    def reason_for(self, name: str) -> str | None:
        """Why ``name`` cannot be married (None when she is a solution)."""
        return self.woman(name).reason

    def to_dict(self) -> dict:
        return {
            "solvable": self.solvable,
            "solutions": [{"name": n, "favourite_colour": self.woman(n).favourite_colour} for n in self.solutions],
            "reason": self.reason,
            "prefers": {"hair_length": self.prefers[0], "hair_colour": self.prefers[1]},
            "approves": None if self.approves is None else list(self.approves),
            "women": [w.to_dict() for w in self.women],
        }

    def summary(self) -> str:
        """A few human lines: the verdict first, then gargamel's wish and one line per woman."""
        if self.solvable:
            first = "solvable: " + ", ".join(f"{n} ({self.woman(n).favourite_colour})" for n in self.solutions)
        else:
            first = f"no solution: {self.reason}"
        lines = [first, f"gargamel prefers {self.prefers[0]}, {self.prefers[1]} hair"
                 + ("" if self.approves is None else f"; approves {', '.join(self.approves) or 'nobody'}")]
        for w in self.women:
            hair = "?" if w.hair is None else f"{w.hair[0]} {w.hair[1]}"
            verdict = "solution" if w.ok else "; ".join(w.reasons)
            lines.append(f"  {w.name} ({hair} hair, likes {w.favourite_colour}): {verdict}")
        return "\n".join(lines)


def check_story(world, *, unreachable: dict[str, str] | None = None) -> StoryCheck:
    """Solve the story of ``world`` (a :class:`sim.world.World`) from its ground truth.

    For each woman, in story order: her hair must match gargamel's ``prefers``; her favourite
    colour must have at least one ring and at least one cylinder in the world; gargamel must
    approve her (she is in his ``approves`` list, or he has none); she must be willing
    (``will_marry``). When nobody passes, the overall reason is the step at which the last
    candidates dropped out: no woman matches, the colours' rings or wells are missing (each missing
    one named), gargamel approves none of them, or no willing woman.

    ``unreachable``: ``{key: message}`` of the objects the robot cannot reach (``people[i]``,
    ``rings[i]``, ``cylinders[i]``; ``mission.reachability``), which count as absent: gargamel
    unreachable, nobody can be married; a woman whose face is unreachable cannot be (the message
    is her reason, after the hair); a colour whose rings or wells are all unreachable has none.
    """
    unreachable = dict(unreachable or {})
    garg = world.gargamel
    prefers = tuple(garg.prefers) if garg.prefers is not None else ("?", "?")
    approves = None if garg.approves is None else tuple(garg.approves)
    keys = {id(p): f"people[{i}]" for i, p in enumerate(world.people)}
    garg_why = unreachable.get(keys[id(garg)])
    ring_colours = {r.colour for i, r in enumerate(world.rings) if f"rings[{i}]" not in unreachable}
    well_colours = {c.colour for i, c in enumerate(world.cylinders) if f"cylinders[{i}]" not in unreachable}
    ring_why: dict[str, list[str]] = {}
    for i, r in enumerate(world.rings):
        if f"rings[{i}]" in unreachable:
            ring_why.setdefault(r.colour, []).append(unreachable[f"rings[{i}]"])
    well_why: dict[str, list[str]] = {}
    for i, c in enumerate(world.cylinders):
        if f"cylinders[{i}]" in unreachable:
            well_why.setdefault(c.colour, []).append(unreachable[f"cylinders[{i}]"])

    women = []
    for p in world.women:
        hair = None if p.hair is None else tuple(p.hair)
        fav = p.favourite_colour
        matches = hair is not None and hair == prefers
        approved = approves is None or p.name in approves
        willing = bool(p.will_marry)
        has_ring = fav in ring_colours
        has_well = fav in well_colours
        face_why = unreachable.get(keys[id(p)])
        reasons = []
        if garg_why is not None:
            reasons.append(garg_why)
        if not matches:
            reasons.append(HAIR_MISMATCH)
        if face_why is not None:
            reasons.append(face_why)
        if not has_ring:
            reasons.append(no_reachable_ring_reason(fav, ring_why[fav]) if fav in ring_why else no_ring_reason(fav))
        if not has_well:
            reasons.append(no_reachable_well_reason(fav, well_why[fav]) if fav in well_why else no_well_reason(fav))
        if not approved:
            reasons.append(NOT_APPROVED)
        if not willing:
            reasons.append(REFUSES)
        women.append(WomanCheck(p.name, hair, fav, matches, approved, willing, has_ring, has_well, tuple(reasons),
                                reachable=face_why is None))

    solutions = tuple(w.name for w in women if w.ok)
    reason = None if solutions else (garg_why or _overall_reason(women, prefers))
    return StoryCheck(
        solvable=bool(solutions),
        solutions=solutions,
        reason=reason,
        reasons=tuple((w.name, w.reason) for w in women if not w.ok),
        prefers=prefers,
        approves=approves,
        women=tuple(women),
    )


def _overall_reason(women: list[WomanCheck], prefers: tuple[str, str]) -> str:
    if not women:
        return NO_WOMAN
    candidates = [w for w in women if w.matches]
    if not candidates:
        return no_match_reason(prefers)
    if not any(w.reachable for w in candidates):
        return "; ".join(next(r for r in w.reasons if r != HAIR_MISMATCH) for w in candidates)
    candidates = [w for w in candidates if w.reachable]
    feasible = [w for w in candidates if w.has_ring and w.has_well]
    if not feasible:
        missing: list[str] = []
        for w in candidates:
            for r in w.reasons:
                if r.startswith(_MISSING):
                    if r not in missing:
                        missing.append(r)
        return "; ".join(missing)
    approved = [w for w in feasible if w.approved]
    if not approved:
        return NO_APPROVED_WOMAN
    return NO_WILLING_WOMAN
