"""Template decoding's pieces that need no model: the string end and the template shape."""

from __future__ import annotations

import logging

import pytest

from emfall.decision.fastgen import COMPACT_GBNF, COMPACT_TEMPLATE, Hole, _string_end
from emfall.decision.reply import COMPACT_REPLY_SCHEMA


def test_string_end_skips_escaped_quotes() -> None:
    assert _string_end(b'abc",') == 3
    assert _string_end(b'a\\"b",') == 4
    assert _string_end(b"a\\\\") is None
    assert _string_end(b'a\\\\"') == 3
    assert _string_end(b"") is None


def test_template_holes_are_the_compact_schema_keys_in_order() -> None:
    holes = [p.name for p in COMPACT_TEMPLATE if isinstance(p, Hole)]
    assert holes == COMPACT_REPLY_SCHEMA["required"]
    decision = COMPACT_TEMPLATE[-2]
    assert isinstance(decision, Hole)
    assert set(decision.options) == set(COMPACT_REPLY_SCHEMA["properties"]["decision"]["enum"])
    # the template's text with the values filled in is what the grammar's root spells
    literals = "".join(p for p in COMPACT_TEMPLATE if isinstance(p, str))
    assert literals == '{"id":,"x":,"y":,"message":"","decision":""}'
    assert "msg ::= char{1,70}" in COMPACT_GBNF


class _ChatOnlyLlama:
    """A stand-in ``llama_cpp.Llama`` with the public chat API only (no internals)."""

    def __init__(self, reply: str) -> None:
        self.reply = reply
        self.calls = 0

    def create_chat_completion(self, **kwargs: object) -> object:
        self.calls += 1
        return iter([{"choices": [{"delta": {"content": self.reply}}]}])


def test_template_decoding_falls_back_to_chat_completion_when_internals_moved(
    caplog: pytest.LogCaptureFixture,
) -> None:
    pytest.importorskip("llama_cpp")
    from emfall.decision.llm import LocalGGUFBackend

    reply = '{"id":1,"x":1.0,"y":2.0,"message":"Person 1 fell: alert.","decision":"alert"}'
    backend = LocalGGUFBackend()
    fake = _ChatOnlyLlama(reply)
    backend._llm = fake  # loaded: a newer llama-cpp-python whose internals the decoder lacks
    with caplog.at_level(logging.WARNING, logger="emfall.decision.llm"):
        out = backend.complete("system", "user", COMPACT_REPLY_SCHEMA, timeout_s=5.0)
        again = backend.complete("system", "user", COMPACT_REPLY_SCHEMA, timeout_s=5.0)
    assert out == reply
    assert again == reply
    assert fake.calls == 2
    assert backend.template_decoding is False
    warned = [r for r in caplog.records if "template decoding unavailable" in r.getMessage()]
    assert len(warned) == 1  # said once, then the chat path is used directly
