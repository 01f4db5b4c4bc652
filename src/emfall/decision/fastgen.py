"""Template decoding of the compact reply on a local llama.cpp model (the fast path).

The compact reply (``emfall.decision.reply.COMPACT_REPLY_SCHEMA``) is a JSON object whose
keys, order and punctuation are fixed; only five values are the model's::

    {"id":3,"x":2.60,"y":-1.10,"message":"Person 3 fell ...","decision":"alert"}
          ^      ^      ^                ^                          ^

A grammar-constrained ``create_chat_completion`` spends one forward pass on every token of
it, the ~17 punctuation and key tokens included, and applies the grammar to the whole
vocabulary (49k tokens) before every pick. :class:`TemplateDecoder` decodes the same reply
with the same model, greedily, under the same constraint, with less work:

- the literal parts (``{"id":``, ``,"x":``, ...) are not sampled: once the model has closed a
  value (its token reaches into the next literal) the rest of the literal is appended and
  evaluated in one batch with that token (a batch costs about half a decode step per token);
- the grammar is checked lazily: the model's arg-max token is tested alone and the grammar is
  applied to the whole vocabulary only when that token is refused (the pick is the same as
  with the grammar first: the best allowed token);
- the decision is the last value and the first character of its first token names it
  (``a``lert, ``e``scalate, ``f``ollow, ``i``dle): decoding stops there, the model's choice
  written out in full;
- the prompt's prefix (the system turn with its examples) stays in llama.cpp's KV cache:
  only the tokens after the longest common prefix with the previous call are evaluated.

The model still writes every value (id, position, message) and chooses the decision; nothing
is filled in from the input.
"""

from __future__ import annotations

import contextlib
import ctypes
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["COMPACT_GBNF", "COMPACT_TEMPLATE", "DecodeStats", "Hole", "TemplateDecoder"]


@dataclass(frozen=True, slots=True)
class Hole:
    """A value the model writes. ``string``: inside quotes (ends at an unescaped ``"``);
    ``options``: one of these words (ends as soon as its first token names one)."""

    name: str
    string: bool = False
    options: tuple[str, ...] = ()


#: The compact reply: literals and holes in order (the key order of COMPACT_REPLY_SCHEMA).
COMPACT_TEMPLATE: tuple[str | Hole, ...] = (
    '{"id":',
    Hole("id"),
    ',"x":',
    Hole("x"),
    ',"y":',
    Hole("y"),
    ',"message":"',
    Hole("message", string=True),
    '","decision":"',
    Hole("decision", options=("alert", "escalate", "follow", "idle")),
    '"}',
)

#: The grammar of the compact reply, no optional whitespace: numbers of at most 4 integer
#: digits and 2 decimals (the prompt holds centimetres), a message of 1-70 characters.
COMPACT_GBNF = r"""
root ::= ("{\"id\":" id ",\"x\":" num ",\"y\":" num ",\"message\":\"" msg
  "\",\"decision\":\"" dec "\"}")
id ::= "null" | "-"? int
num ::= "null" | "-"? int ("." [0-9] [0-9]?)?
int ::= [0-9] | [1-9] [0-9] | [1-9] [0-9] [0-9] | [1-9] [0-9] [0-9] [0-9]
msg ::= char{1,70}
char ::= [^"\\\x00-\x1F\x7F] | "\\" (["\\/bfnrt] | "u" hex hex hex hex)
hex ::= [0-9a-fA-F]
dec ::= "alert" | "escalate" | "follow" | "idle"
"""


@dataclass(slots=True)
class DecodeStats:
    """What one decode did: tokens evaluated as prompt (after the cached prefix), tokens the
    model sampled, literal tokens appended without sampling, forward passes, and how often
    the grammar had to be applied to the whole vocabulary."""

    prompt_tokens: int = 0
    cached_tokens: int = 0
    sampled_tokens: int = 0
    forced_tokens: int = 0
    forward_passes: int = 0
    full_grammar_checks: int = 0
    seconds: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, float]:
        return {
            "prompt_tokens": float(self.prompt_tokens),
            "cached_tokens": float(self.cached_tokens),
            "sampled_tokens": float(self.sampled_tokens),
            "forced_tokens": float(self.forced_tokens),
            "forward_passes": float(self.forward_passes),
            "full_grammar_checks": float(self.full_grammar_checks),
            "seconds": self.seconds,
        }


def _string_end(text: bytes) -> int | None:
    """Index of the first unescaped ``"`` in ``text`` (None: the string goes on)."""
    escaped = False
    for i, c in enumerate(text):
        if escaped:
            escaped = False
        elif c == 0x5C:  # backslash
            escaped = True
        elif c == 0x22:  # quote
            return i
    return None


class TemplateDecoder:
    """Greedy, grammar-checked decoding of a fixed-shape reply on a ``llama_cpp.Llama``.

    Not thread-safe (one llama.cpp context): the caller serialises calls.
    """

    def __init__(
        self,
        llm: Any,
        template: tuple[str | Hole, ...] = COMPACT_TEMPLATE,
        gbnf: str = COMPACT_GBNF,
    ) -> None:
        import llama_cpp

        self._lc = llama_cpp
        self.llm = llm
        self.template = template
        kinds = [isinstance(p, str) for p in template]
        if len(template) < 3 or kinds != [i % 2 == 0 for i in range(len(template))]:
            raise ValueError("a template alternates literal, value, literal, ..., literal")
        for p in template:
            if isinstance(p, Hole) and len({o[:1] for o in p.options}) != len(p.options):
                raise ValueError(f"the words of {p.name!r} must start with distinct characters")
        vocab = llama_cpp.llama_model_get_vocab(llm.model)
        self._grammar = llama_cpp.llama_sampler_init_grammar(vocab, gbnf.strip().encode(), b"root")
        if not self._grammar:
            raise ValueError("llama.cpp refused the reply grammar")
        self.n_vocab = int(llama_cpp.llama_vocab_n_tokens(vocab))
        self._eos = int(llama_cpp.llama_vocab_eos(vocab))
        td = llama_cpp.llama_token_data
        self._one = (td * 1)()
        self._one_arr = llama_cpp.llama_token_data_array(
            data=self._one, size=1, selected=-1, sorted=False
        )
        self._all = (td * self.n_vocab)()
        self._all_arr = llama_cpp.llama_token_data_array(
            data=self._all, size=self.n_vocab, selected=-1, sorted=False
        )
        dtype = np.dtype([("id", np.int32), ("logit", np.float32), ("p", np.float32)])
        if dtype.itemsize != ctypes.sizeof(td):
            raise ValueError("unexpected llama_token_data layout")
        self._all_np = np.frombuffer(memoryview(self._all).cast("B"), dtype=dtype)
        self._all_np["id"] = np.arange(self.n_vocab, dtype=np.int32)
        self._formatter: Any = None
        self._pieces: dict[int, bytes] = {}
        self._literal_tokens: dict[bytes, list[int]] = {}
        self.last = DecodeStats()

    def close(self) -> None:
        if self._grammar:
            self._lc.llama_sampler_free(self._grammar)
            self._grammar = None

    def __del__(self) -> None:  # pragma: no cover - interpreter teardown order varies
        with contextlib.suppress(Exception):
            self.close()

    # ------------------------------------------------------------------ helpers

    def _piece(self, tok: int) -> bytes:
        p = self._pieces.get(tok)
        if p is None:
            p = bytes(self.llm.detokenize([tok]))
            self._pieces[tok] = p
        return p

    def _tokens(self, text: bytes) -> list[int]:
        toks = self._literal_tokens.get(text)
        if toks is None:
            toks = list(self.llm.tokenize(text, add_bos=False, special=False))
            if b"".join(self._piece(t) for t in toks) != text:
                raise ValueError(f"literal {text!r} does not round-trip through the tokenizer")
            self._literal_tokens[text] = toks
        return toks

    def _logits(self) -> np.ndarray:
        ptr = self._lc.llama_get_logits_ith(self.llm.ctx, -1)
        return np.ctypeslib.as_array(ptr, shape=(self.n_vocab,))

    def _pick(self, stats: DecodeStats) -> int:
        """The best token the grammar allows (greedy), testing the arg-max alone first."""
        logits = self._logits()
        best = int(np.argmax(logits))
        if best != self._eos:
            self._one[0].id = best  # type: ignore[assignment]
            self._one[0].logit = float(logits[best])
            self._one[0].p = 0.0
            self._one_arr.selected = -1
            self._lc.llama_sampler_apply(self._grammar, ctypes.byref(self._one_arr))
            if np.isfinite(self._one[0].logit):
                return best
        stats.full_grammar_checks += 1
        self._all_np["logit"] = logits
        self._all_np["id"] = np.arange(self.n_vocab, dtype=np.int32)
        self._all_arr.size = self.n_vocab
        self._all_arr.selected = -1
        self._all_arr.sorted = False
        self._lc.llama_sampler_apply(self._grammar, ctypes.byref(self._all_arr))
        k = int(np.argmax(self._all_np["logit"][: self._all_arr.size]))
        if not np.isfinite(self._all_np["logit"][k]):
            raise RuntimeError("the grammar allows no token")
        return int(self._all_np["id"][k])

    def _accept(self, tok: int) -> None:
        self._lc.llama_sampler_accept(self._grammar, tok)

    def _eval(self, tokens: list[int], stats: DecodeStats) -> None:
        self.llm.eval(tokens)
        stats.forward_passes += 1

    # ------------------------------------------------------------------ decoding

    def prompt_tokens(self, system: str, user: str) -> list[int]:
        """The chat prompt (the model's own chat template) ready for the reply."""
        from llama_cpp.llama_chat_format import Jinja2ChatFormatter

        template = self.llm.metadata.get("tokenizer.chat_template")
        messages = [{"role": "system", "content": system}, {"role": "user", "content": user}]
        if template:
            if self._formatter is None:  # compiled once (a Jinja template)
                eos = self._piece(self._eos).decode("utf-8", "replace")
                self._formatter = Jinja2ChatFormatter(
                    template=template, eos_token=eos, bos_token=""
                )
            text = self._formatter(messages=messages).prompt
        else:  # ChatML
            text = "".join(f"<|im_start|>{m['role']}\n{m['content']}<|im_end|>\n" for m in messages)
            text += "<|im_start|>assistant\n"
        return list(self.llm.tokenize(text.encode("utf-8"), add_bos=False, special=True))

    def decode(self, prompt: list[int], *, deadline: float | None = None) -> str:
        """The reply to ``prompt`` (tokens; :meth:`prompt_tokens`); ``TimeoutError`` once
        ``deadline`` (``time.monotonic``) passes (checked before every forward pass)."""
        t0 = time.perf_counter()
        stats = DecodeStats()
        self.last = stats
        self._lc.llama_sampler_reset(self._grammar)
        llm = self.llm
        first = self.template[0]
        assert isinstance(first, str)
        lit = self._tokens(first.encode())
        for t in lit:
            self._accept(t)
        full = list(prompt) + lit
        # the KV cache holds llm.input_ids[:llm.n_tokens]: keep the common prefix
        n = int(llm.n_tokens)
        cached = 0
        if n:
            held = llm.input_ids[: min(n, len(full))]
            same = np.asarray(held) == np.asarray(full[: len(held)])
            cached = int(np.argmin(same)) if not same.all() else len(held)
        cached = min(cached, len(full) - 1)  # the last token is evaluated for its logits
        llm.n_tokens = cached
        stats.cached_tokens = cached
        stats.prompt_tokens = len(full) - cached
        pending = full[cached:]
        out = bytearray(first.encode())
        part, hole_start = 1, len(out)
        while True:
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError("generation passed its deadline")
            self._eval(pending, stats)
            tok = self._pick(stats)
            self._accept(tok)
            stats.sampled_tokens += 1
            out += self._piece(tok)
            pending = [tok]
            while True:  # close every value this token closed
                hole = self.template[part]
                literal = str(self.template[part + 1]).encode()
                assert isinstance(hole, Hole)
                text = bytes(out[hole_start:])
                if hole.options:  # a word: its first character names it
                    named = [o for o in hole.options if o.encode()[:1] == text[:1]]
                    if len(named) != 1:
                        break
                    word = named[0].encode()
                    if not (word + literal).startswith(text[: len(word) + len(literal)]):
                        raise RuntimeError(f"{text!r} does not spell {word!r}")
                    if part + 2 >= len(self.template):  # the last value: the rest is literal
                        out[hole_start:] = word + literal
                        part = len(self.template)
                        break
                    # the word is the model's choice: the rest of it is written, not sampled
                    found: int | None = 0
                    literal = word + literal
                elif hole.string:
                    found = _string_end(text)
                else:
                    found = text.find(literal[:1])
                if found is None or found < 0:
                    break  # the value goes on
                end = found
                consumed = text[end:]  # the start of the literal after the value
                part += 2
                if len(consumed) >= len(literal):  # the token covers the literal
                    hole_start += end + len(literal)
                    continue
                rest = literal[len(consumed) :]
                forced = self._tokens(rest)
                for t in forced:
                    self._accept(t)
                stats.forced_tokens += len(forced)
                out += rest
                hole_start = len(out)
                pending.extend(forced)
                break
            if part >= len(self.template):
                break
        stats.seconds = time.perf_counter() - t0
        return out.decode("utf-8", "replace")
