"""Typed planning failures (after Nav2's ``nav2_core/planner_exceptions.hpp``).

Every planner in ``navigation`` raises one of these instead of returning ``None`` or printing;
behaviours turn them into FAILURE with the exception's message as ``feedback_message``.
"""

from __future__ import annotations


class PlanningError(Exception):
    """Base class of every planning failure; ``reason`` is a short machine-readable tag."""

    reason = "planning_failed"


class StartOccupied(PlanningError):
    """The start pose lies on a lethal or inscribed cell, or outside the map."""

    reason = "start_occupied"


class GoalOccupied(PlanningError):
    """The goal pose lies on a lethal or inscribed cell, or outside the map."""

    reason = "goal_occupied"


class NoPathFound(PlanningError):
    """The search space was exhausted without reaching the goal."""

    reason = "no_path_found"


class PlanningTimedOut(PlanningError):
    """The expansion or time budget ran out before the goal was reached."""

    reason = "planning_timed_out"
