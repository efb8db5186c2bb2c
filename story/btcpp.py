"""BehaviorTree.CPP v4's control nodes for py_trees' XML parser: what the parser lacks.

``py_trees.parsers.behaviour_tree_xml`` reads BT.CPP v4 files (SubTrees with remapped ports,
``<Include>``, a node registry), but its own control tags are py_trees' (``Sequence`` with a
``memory`` attribute, ``Parallel`` with a py_trees policy, the py_trees decorators by class name).
This module registers BT.CPP's names with BT.CPP's semantics, each mapped onto a py_trees
composite or decorator (so rendering, ``tip()``, ``stop()`` and the visitors work as on any
py_trees tree), as ``PortsMixin`` classes the parser prefers to its built-ins:

=======================  ==============================================================
BT.CPP v4                here
=======================  ==============================================================
ReactiveSequence         ``Sequence(memory=False)``: every tick from the first child
ReactiveFallback         ``Selector(memory=False)``: every tick from the first child
Sequence                 ``Sequence(memory=True)``: resumes a RUNNING child; a FAILURE
                         starts it over next time
SequenceWithMemory       ``Sequence``: resumes a RUNNING child, and after a FAILURE the child
                         that failed (only a halt starts it over)
Fallback                 ``Selector(memory=True)``: resumes a RUNNING child
Parallel                 ``success_count``/``failure_count`` (negative: from the number of
                         children, -1 all); a child that ended is not ticked again until the
                         Parallel ends; FAILURE as soon as success cannot be reached
Inverter                 ``Inverter`` (RUNNING passes)
ForceSuccess             ``FailureIsSuccess`` (RUNNING passes)
ForceFailure             ``SuccessIsFailure`` (RUNNING passes)
RetryUntilSuccessful     ``num_attempts`` (-1 forever): the child again within the same tick
                         after a FAILURE
Repeat                   ``num_cycles`` (-1 forever): the child again within the same tick
                         after a SUCCESS
AlwaysSuccess, AlwaysFailure   leaves
=======================  ==============================================================

And one of py_trees' that BT.CPP has not: ``ReactiveParallel`` (``Parallel`` with
``SuccessOnAll(synchronise=False)``): every child every tick, SUCCESS when all succeed in one
tick, FAILURE when one fails; the mission's sensing runs beside its jobs so.

``CONTROL_NODES`` is the registry part ``{tag: class}``; a node's ``KIND`` is its BT.CPP model
category (Control, Decorator, Action, Condition) and ``DESCRIPTION`` its one line.
"""

from __future__ import annotations

import py_trees
from py_trees.ports import PortInformation, PortsMixin

Status = py_trees.common.Status


class _Ports:
    """Input values with their declared defaults where the node was built without the parser
    (no ``setup_ports``): control nodes work the same in Python."""

    def value(self, port: str):
        if getattr(self, "_blackboard_client", None) is None:
            return self.input_ports()[port].default_value
        return self.get_input(port)


class _Composite(_Ports, PortsMixin, register=False):
    KIND = "Control"
    INPUT_PORTS: dict = {}
    OUTPUT_PORTS: dict = {}


class _Ordered(_Composite, register=False):
    """A sequence or a selector: py_trees' own, with ``MEMORY`` (resume a RUNNING child or not);
    named after its type by default."""

    MEMORY: bool

    def __init__(self, name: str | None = None, children=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name or type(self).__name__, memory=self.MEMORY, children=children,
                         behaviour_class_name=behaviour_class_name)


class ReactiveSequence(_Ordered, py_trees.composites.Sequence):
    DESCRIPTION = "ticks every child in order every tick; FAILURE or RUNNING of one ends the tick (halting those after it)"
    MEMORY = False


class Sequence(_Ordered, py_trees.composites.Sequence):
    DESCRIPTION = "ticks the children in order, resuming a RUNNING one; a FAILURE starts it over next time"
    MEMORY = True


class SequenceWithMemory(_Ordered, py_trees.composites.Sequence):
    DESCRIPTION = "like Sequence, but after a FAILURE the next tick resumes at the child that failed (a halt starts it over)"
    MEMORY = True

    def __init__(self, name: str | None = None, children=None, *, behaviour_class_name: str | None = None):
        super().__init__(name, children, behaviour_class_name=behaviour_class_name)
        self._failed_at: int | None = None

    def tick(self):
        resume = self._failed_at if self.status == Status.FAILURE else None
        self._failed_at = None
        if resume is None:
            yield from super().tick()
        else:  # as if it were still running at the child that failed
            if self.status != Status.RUNNING:
                self.initialise()
            for child in self.children[resume + 1:]:
                if child.status != Status.INVALID:
                    child.stop(Status.INVALID)
            self.current_child = self.children[resume]
            self.status = Status.RUNNING
            yield from super().tick()
        if self.status == Status.FAILURE and self.current_child is not None:
            self._failed_at = self.children.index(self.current_child)

    def stop(self, new_status: Status = Status.INVALID) -> None:
        if new_status == Status.INVALID:
            self._failed_at = None
        super().stop(new_status)


class ReactiveFallback(_Ordered, py_trees.composites.Selector):
    DESCRIPTION = "ticks the children in priority order every tick; the first that does not fail is the answer (lower ones halted)"
    MEMORY = False


class Fallback(_Ordered, py_trees.composites.Selector):
    DESCRIPTION = "ticks the children in order until one does not fail, resuming a RUNNING one"
    MEMORY = True


class Parallel(_Composite, py_trees.composites.Parallel):
    DESCRIPTION = ("ticks every child not yet done; SUCCESS at success_count successes, FAILURE at failure_count "
                   "failures or when success can no longer be reached (then the others are halted)")
    INPUT_PORTS = {
        "success_count": PortInformation(int, required=False, default_value=-1,
                                         description="successes needed (negative: children + 1 + it; -1 all)"),
        "failure_count": PortInformation(int, required=False, default_value=1,
                                         description="failures that end it (negative: children + 1 + it)"),
    }

    def __init__(self, name: str = "Parallel", children=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, policy=py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=True),
                         children=children, behaviour_class_name=behaviour_class_name)
        self._done: dict[int, Status] = {}

    def _threshold(self, port: str) -> int:
        n = self.value(port)
        return len(self.children) + 1 + n if n < 0 else n

    def tick(self):
        if self.status != Status.RUNNING:
            self._done = {}
            for child in self.children:
                if child.status != Status.INVALID:
                    child.stop(Status.INVALID)
            self.initialise()
        need_success, need_failure = self._threshold("success_count"), self._threshold("failure_count")
        for i, child in enumerate(self.children):
            if i in self._done:
                continue
            for node in child.tick():
                yield node
            if child.status in (Status.SUCCESS, Status.FAILURE):
                self._done[i] = child.status
        successes = sum(s == Status.SUCCESS for s in self._done.values())
        failures = len(self._done) - successes
        if successes >= need_success:
            new = Status.SUCCESS
        elif failures >= need_failure or len(self.children) - failures < need_success:
            new = Status.FAILURE
        else:
            new = Status.RUNNING
        running = [c for c in self.children if c.status == Status.RUNNING]
        self.current_child = running[0] if running else (self.children[-1] if self.children else None)
        if new == Status.RUNNING:
            self.status = new
        else:
            self._done = {}
            for child in self.children:
                if child.status == Status.RUNNING:
                    child.stop(Status.INVALID)
            self.stop(new)
        yield self


class ReactiveParallel(_Composite, py_trees.composites.Parallel):
    DESCRIPTION = ("(py_trees, not BT.CPP) ticks every child every tick; SUCCESS when all succeed in one tick, "
                   "FAILURE when one fails")

    def __init__(self, name: str = "ReactiveParallel", children=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, policy=py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=False),
                         children=children, behaviour_class_name=behaviour_class_name)


class _Decorator(_Ports, PortsMixin, register=False):
    KIND = "Decorator"
    INPUT_PORTS: dict = {}
    OUTPUT_PORTS: dict = {}


class Inverter(_Decorator, py_trees.decorators.Inverter):
    DESCRIPTION = "SUCCESS for FAILURE and FAILURE for SUCCESS; RUNNING passes"

    def __init__(self, name: str = "Inverter", child=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)


class ForceSuccess(_Decorator, py_trees.decorators.FailureIsSuccess):
    DESCRIPTION = "SUCCESS whatever the child ended with; RUNNING passes"

    def __init__(self, name: str = "ForceSuccess", child=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)


class ForceFailure(_Decorator, py_trees.decorators.SuccessIsFailure):
    DESCRIPTION = "FAILURE whatever the child ended with; RUNNING passes"

    def __init__(self, name: str = "ForceFailure", child=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)


class _Loop(_Decorator, py_trees.decorators.Decorator, register=False):
    """Ticks the child again within the same tick while it ends with ``AGAIN``, up to the port's
    count (-1: forever); RUNNING passes; the other ending ends it."""

    AGAIN: Status
    PORT: str

    def __init__(self, name: str, child=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)
        self.count = 0

    def initialise(self) -> None:
        self.count = 0

    def tick(self):
        if self.status != Status.RUNNING:
            self.initialise()
        limit = self.value(self.PORT)
        while True:
            for node in self.decorated.tick():
                yield node
            status = self.decorated.status
            if status == self.AGAIN:
                self.count += 1
                if limit < 0 or self.count < limit:
                    self.decorated.stop(Status.INVALID)  # reset it, as BT.CPP's resetChild()
                    continue
                new = status
            else:
                new = status
            break
        self.feedback_message = f"{self.count} of {limit if limit >= 0 else 'forever'}"
        if new == Status.RUNNING:
            self.status = new
        else:
            self.stop(new)
        yield self

    def update(self) -> Status:  # not called: tick() decides
        return self.decorated.status


class RetryUntilSuccessful(_Loop):
    DESCRIPTION = "after a FAILURE ticks the child again (in the same tick), up to num_attempts tries (-1 forever)"
    AGAIN, PORT = Status.FAILURE, "num_attempts"
    INPUT_PORTS = {"num_attempts": PortInformation(int, description="tries in all (-1: until it succeeds)")}

    def __init__(self, name: str = "RetryUntilSuccessful", child=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)


class Repeat(_Loop):
    DESCRIPTION = "after a SUCCESS ticks the child again (in the same tick), num_cycles times in all (-1 forever); FAILURE ends it"
    AGAIN, PORT = Status.SUCCESS, "num_cycles"
    INPUT_PORTS = {"num_cycles": PortInformation(int, description="successes in all (-1: until it fails)")}

    def __init__(self, name: str = "Repeat", child=None, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)


class _Leaf(_Ports, PortsMixin, py_trees.behaviour.Behaviour, register=False):
    KIND = "Action"
    INPUT_PORTS: dict = {}
    OUTPUT_PORTS: dict = {}
    STATUS: Status

    def __init__(self, name: str, *, behaviour_class_name: str | None = None):
        super().__init__(name=name, behaviour_class_name=behaviour_class_name)

    def update(self) -> Status:
        return self.STATUS


class AlwaysSuccess(_Leaf):
    DESCRIPTION = "SUCCESS"
    STATUS = Status.SUCCESS

    def __init__(self, name: str = "AlwaysSuccess", *, behaviour_class_name: str | None = None):
        super().__init__(name=name, behaviour_class_name=behaviour_class_name)


class AlwaysFailure(_Leaf):
    DESCRIPTION = "FAILURE"
    STATUS = Status.FAILURE

    def __init__(self, name: str = "AlwaysFailure", *, behaviour_class_name: str | None = None):
        super().__init__(name=name, behaviour_class_name=behaviour_class_name)


#: BT.CPP's control nodes (and ReactiveParallel) for a parser registry: {tag: class}
CONTROL_NODES: dict[str, type] = {c.__name__: c for c in (
    ReactiveSequence, Sequence, SequenceWithMemory, ReactiveFallback, Fallback, Parallel, ReactiveParallel,
    Inverter, ForceSuccess, ForceFailure, RetryUntilSuccessful, Repeat, AlwaysSuccess, AlwaysFailure)}
