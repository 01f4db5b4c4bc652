"""The decision stage (paper §III-D): structured state, the deterministic rule policy (the
safety path) and the optional LLM policy whose answers are validated (docs/decision.md)."""

from emfall.decision.build import build_inputs, event_id_of, posture_of, target_state
from emfall.decision.rule import DecisionPolicy, RulePolicy, rule_kind
from emfall.decision.stage import DecisionStage, emergency_actions
from emfall.decision.state import (
    DECISION_INPUT_SCHEMA,
    SCHEMA_VERSION,
    DecisionInput,
    FallInfo,
    PlanState,
    SchemaError,
    TargetState,
)

__all__ = [
    "DECISION_INPUT_SCHEMA",
    "SCHEMA_VERSION",
    "DecisionInput",
    "DecisionPolicy",
    "DecisionStage",
    "FallInfo",
    "PlanState",
    "RulePolicy",
    "SchemaError",
    "TargetState",
    "build_inputs",
    "emergency_actions",
    "event_id_of",
    "posture_of",
    "rule_kind",
    "target_state",
]
