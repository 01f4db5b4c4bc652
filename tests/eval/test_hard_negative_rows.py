"""The report's hard-negative rows (a pet jumping off furniture among them) and the pet-jump
truth read from a sequence's object rows."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from emfall.eval.comparison_report import _hard_negative_section
from emfall.eval.protocol import SequenceOutcome, SplitResult
from emfall.eval.tracks import _pet_jump_off_s
from emfall.sim.scenes.dataset import OBJECT_DTYPE


def _out(seq_id: str, activity: str, predicted: bool) -> SequenceOutcome:
    return SequenceOutcome(seq_id, activity, False, predicted, float(predicted), 0, np.nan, np.nan)


def test_pet_jump_row_counts_false_alarms_on_sequences_where_a_pet_jumps() -> None:
    ours = [_out("a", "walk", True), _out("b", "walk", False), _out("c", "bend", True)]
    theirs = [_out("a", "walk", False), _out("b", "walk", False), _out("c", "bend", False)]
    by_method = {
        "emfall": [SplitResult("normal", 0, {}, {}, ours)],
        "lt_fall": [SplitResult("normal", 0, {}, {}, theirs)],
    }
    activity = {"a": "walk", "b": "walk", "c": "bend"}
    lines = _hard_negative_section(
        by_method, activity, {"a": True, "b": True, "c": False}, {"a": True, "b": False}
    )
    rows = {ln.split(" | ")[0].lstrip("| "): ln for ln in lines if ln.startswith("| ")}
    assert rows["a pet jumping off furniture"] == (
        "| a pet jumping off furniture | 1 | 100.0% | 0.0% |"
    )
    assert rows["with a pet (any)"] == "| with a pet (any) | 2 | 50.0% | 0.0% |"
    assert rows["bending to the floor"] == "| bending to the floor | 1 | 100.0% | 0.0% |"
    assert "lying down on the floor on purpose" not in rows  # none tested: no row


def test_pet_jump_times_are_the_starts_of_each_pets_jump_off_clips() -> None:
    vocab = np.array(["walk", "sit", "jump_off", "jump_on"])
    rows = []
    pet = ["walk", "jump_on", "sit", "jump_off", "jump_off", "walk", "jump_off"]
    for f, act in enumerate(pet):
        for oid, kind, a in ((0, 0, "jump_off"), (1, 1, act)):  # the person's rows never count
            r = np.zeros(1, OBJECT_DTYPE)
            r["frame"], r["object_id"], r["kind"] = f, oid, kind
            r["activity"] = int(np.flatnonzero(vocab == a)[0])
            rows.append(r)
    seq = SimpleNamespace(
        arrays={"objects": np.concatenate(rows), "activity_vocab": vocab},
        timestamp_s=np.arange(len(pet)) * 0.1,
    )
    assert _pet_jump_off_s(seq) == (0.30000000000000004, 0.6000000000000001)
    seq.arrays["activity_vocab"] = np.array(["walk", "sit", "jump", "jump_on"])
    assert _pet_jump_off_s(seq) == ()
