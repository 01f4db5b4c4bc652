"""The LLM inside ``Pipeline.step`` without ever waiting on it.

How the safety path stays independent of the model:

1. ``Pipeline.step`` decides with the :class:`RulePolicy` first and returns those actions in
   the same call — a fall's ``alert`` is in the ``StepResult`` of the frame whose
   ``FallEvent`` it answers, whatever the LLM does.
2. The step then hands ``(DecisionInput, rule action)`` to :meth:`LLMAdvisor.submit`, which
   only appends to a bounded queue under a lock (no I/O, no waiting; a full queue drops its
   oldest follow request — or, with only alerts queued, the oldest alert request — and counts
   it).
3. A daemon worker thread asks the model (:meth:`LLMPolicy.ask`, deadline ``timeout_s``).
   Alert and escalation requests go before follow requests; of the follow requests only the
   newest is kept (older ones are stale).
4. A reply that validates becomes an *annotation*: an ``Action`` of the same kind with
   ``policy = "llm"``, the model's message, ``annotates`` = the rule action's ``alert_id``
   and ``alert_id`` = that id + ``":llm"``. ``Pipeline.step`` returns the annotations that
   have arrived since the previous step (:meth:`drain`). An invalid, late or failing reply
   yields nothing: the rule's action already stands; the failure is counted.

So the model can only add text after the fact; it can neither delay, cancel nor change a
decision.
"""

from __future__ import annotations

import logging
import threading
from collections import deque

from emfall.decision.llm import LLMPolicy
from emfall.decision.state import DecisionInput
from emfall.types import Action

__all__ = ["LLMAdvisor"]

log = logging.getLogger(__name__)


class LLMAdvisor:
    """Runs an :class:`LLMPolicy` on a worker thread (see the module docstring).

    Parameters
    ----------
    policy
        The LLM policy (its backend is called only from the worker thread).
    queue_size
        Most requests kept waiting.
    """

    def __init__(self, policy: LLMPolicy, queue_size: int = 8) -> None:
        self.policy = policy
        self.queue_size = queue_size
        self._pending: deque[tuple[DecisionInput, Action]] = deque()
        self._done: list[Action] = []
        self._cond = threading.Condition()
        self._thread: threading.Thread | None = None
        self._closed = False
        #: Requests dropped because the queue was full or superseded.
        self.dropped = 0

    def submit(self, inp: DecisionInput, rule_action: Action) -> None:
        """Queue a request; returns at once."""
        with self._cond:
            if self._closed:
                return
            if rule_action.kind == "follow":
                # Only the newest follow request is worth an answer.
                stale = [p for p in self._pending if p[1].kind == "follow"]
                for p in stale:
                    self._pending.remove(p)
                self.dropped += len(stale)
            if len(self._pending) >= self.queue_size:
                self._pending.popleft()
                self.dropped += 1
            self._pending.append((inp, rule_action))
            self._cond.notify()
            if self._thread is None:
                self._thread = threading.Thread(
                    target=self._run, name="emfall-llm-advisor", daemon=True
                )
                self._thread.start()

    def drain(self) -> tuple[Action, ...]:
        """The annotations that arrived since the last call; returns at once."""
        with self._cond:
            out, self._done = self._done, []
        return tuple(out)

    def pending(self) -> int:
        """Requests waiting for the worker."""
        with self._cond:
            return len(self._pending)

    def close(self) -> None:
        """Stop taking requests; the worker ends after its current call."""
        with self._cond:
            self._closed = True
            self._pending.clear()
            self._cond.notify_all()

    def reset(self) -> None:
        """Forget waiting requests and undelivered annotations (a new recording)."""
        with self._cond:
            self._pending.clear()
            self._done = []

    def _next(self) -> tuple[DecisionInput, Action] | None:
        with self._cond:
            while not self._pending and not self._closed:
                self._cond.wait()
            if self._closed:
                return None
            for item in self._pending:  # alerts and escalations first
                if item[1].kind in ("alert", "escalate"):
                    self._pending.remove(item)
                    return item
            return self._pending.popleft()

    def _run(self) -> None:
        while True:
            item = self._next()
            if item is None:
                return
            inp, rule = item
            try:
                outcome = self.policy.ask(inp, rule)
            except Exception:  # a bug in the LLM path must not end the worker
                log.exception("LLM advisor failed")
                continue
            if outcome.action.fallback:
                log.debug("LLM answer rejected: %s", outcome.error)
                continue
            a = outcome.action
            note = Action(
                kind=a.kind,
                timestamp_s=a.timestamp_s,
                message=a.message,
                track_id=a.track_id,
                alert_id=None if rule.alert_id is None else rule.alert_id + ":llm",
                position=a.position,
                cmd_vel=a.cmd_vel,
                evidence=dict(a.evidence),
                policy="llm",
                annotates=rule.alert_id,
            )
            with self._cond:
                if not self._closed:
                    self._done.append(note)
