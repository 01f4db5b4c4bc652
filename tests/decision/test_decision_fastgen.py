"""Template decoding's pieces that need no model: the string end and the template shape."""

from __future__ import annotations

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
