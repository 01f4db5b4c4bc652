"""The decision stage (paper §III-D): structured state, the deterministic rule policy (the
safety path) and the optional LLM policy whose answers are validated (docs/decision.md)."""

from emfall.decision.advisor import LLMAdvisor
from emfall.decision.build import build_inputs, event_id_of, posture_of, target_state
from emfall.decision.llm import (
    BackendError,
    LLMBackend,
    LLMPolicy,
    LLMStats,
    LocalGGUFBackend,
    OpenAIServerBackend,
    backend_from_config,
    shipped_gguf_path,
    system_prompt,
)
from emfall.decision.reply import (
    REPLY_SCHEMA,
    LlmReply,
    ReplyError,
    expected_numbers,
    number_errors,
    parse_reply,
    user_prompt,
    validate_reply,
)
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
    "REPLY_SCHEMA",
    "SCHEMA_VERSION",
    "BackendError",
    "DecisionInput",
    "DecisionPolicy",
    "DecisionStage",
    "FallInfo",
    "LLMAdvisor",
    "LLMBackend",
    "LLMPolicy",
    "LLMStats",
    "LlmReply",
    "LocalGGUFBackend",
    "OpenAIServerBackend",
    "PlanState",
    "ReplyError",
    "RulePolicy",
    "SchemaError",
    "TargetState",
    "backend_from_config",
    "build_inputs",
    "emergency_actions",
    "event_id_of",
    "expected_numbers",
    "number_errors",
    "parse_reply",
    "posture_of",
    "rule_kind",
    "shipped_gguf_path",
    "system_prompt",
    "target_state",
    "user_prompt",
    "validate_reply",
]
