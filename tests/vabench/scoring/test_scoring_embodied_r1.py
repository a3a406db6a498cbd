"""The ``embodied-r1`` protocol against a reference written from Embodied-R1's own scripts:
the same answers give the same per-sample numbers (to 1e-6), the same dropped samples, and
the same aggregates as those scripts print."""

from __future__ import annotations

import io
import json
import math

import _er1_answers as A
import _er1_reference as ref
import numpy as np
import pytest
from PIL import Image

from vabench.answer import Answer
from vabench.protocols import EMBODIED_R1
from vabench.region import Region
from vabench.sample import ImageRef, Sample
from vabench.scoring import score_sample, summarize

NO_ANSWER = Answer.failure("malformed", "not read by vabench's parser here")


def _png(w: int = A.W, h: int = A.H) -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", (w, h), (90, 90, 90)).save(buf, format="PNG")
    return buf.getvalue()


class _Rec:
    """What `summarize` reads of a run-log record."""

    def __init__(self, sample: Sample, score) -> None:
        self.suite, self.id, self.task = sample.suite, sample.id, sample.task
        self.status, self.metrics, self.counted = score.status, score.metrics, score.counted
        self.group = self.subtask = None


def _ours(sample: Sample, raw: str):
    return score_sample(sample, NO_ANSWER, EMBODIED_R1, raw=raw)


def _check_points(samples, answers, outcomes, hits_key):
    kept, recs = [], []
    for sample, raw, (outcome, theirs) in zip(samples, answers, outcomes, strict=True):
        mine = _ours(sample, raw)
        recs.append(_Rec(sample, mine))
        if outcome == "kept":
            kept.append(theirs)
            assert mine.counted, (raw, mine)
            assert mine.metrics["hits"] == theirs[hits_key] and mine.metrics["n_points"] == theirs["total_points"], raw
            assert mine.metrics["accuracy"] == pytest.approx(100 * theirs["accuracy_score"], abs=1e-6), raw
        else:
            assert not mine.counted and mine.reason.startswith("dropped: "), (raw, mine)
            assert ("run stops" in mine.reason) == (outcome == "stopped"), (raw, mine.reason)
    summary = summarize(recs, EMBODIED_R1)[samples[0].suite]
    assert summary["accuracy"]["value"] == pytest.approx(100 * ref.micro(kept, hits_key), abs=1e-6)
    return kept


def test_vabench_point_answers_read_as_embodied_r1_reads_them(tmp_path):
    image = _png()
    samples = [Sample(id=f"p{i}", suite="vabench-point", task="point", images=(ImageRef(data=image),),
                      width=A.W, height=A.H, instruction="x", region=Region(boxes=[A.BOX], size=(A.W, A.H)))
               for i in range(len(A.POINTS))]
    outcomes = [ref.vabench_point(raw, A.BOX, Image.open(io.BytesIO(image)).convert("RGB"), tmp_path)
                for raw in A.POINTS]
    kept = _check_points(samples, A.POINTS, outcomes, "points_in_bbox")
    assert len(A.POINTS) >= 40
    assert 5 <= len(A.POINTS) - len(kept)  # quoted numbers, flat pairs, dicts, nested entries …
    assert {o for o, _ in outcomes} == {"kept", "dropped"}


def test_roborefit_answers_against_boxes_as_shipped(tmp_path):
    answers = A.ROBOREFIT + A.ROBOREFIT_STOPS
    boxes = [A.ROBOREFIT_BOXES[i % len(A.ROBOREFIT_BOXES)] for i in range(len(answers))]
    root = tmp_path / "roborefit-test"
    root.mkdir()
    records = [{"id": i, "problem": "pass me the glue stick", "image": f"image_{i}.png", "instruction": "…",
                "instruction_2": "…", "bbox": box} for i, box in enumerate(boxes)]
    (root / "roborefit_test.json").write_text(json.dumps(records))
    image = _png()
    for i in range(len(records)):
        (root / f"image_{i}.png").write_bytes(image)
    from vabench.suites import load_suite

    loaded = load_suite("roborefit-test", data_dir=tmp_path)  # <data>/roborefit-test/, Embodied-R1's ids
    outcomes = [ref.roborefit(raw, box, Image.open(io.BytesIO(image)).convert("RGB"), tmp_path)
                for raw, box in zip(answers, boxes, strict=True)]
    kept = _check_points(list(loaded.samples), answers, outcomes, "points_in_box")
    assert len(A.ROBOREFIT) >= 40 and "stopped" in {o for o, _ in outcomes}
    # the point at x = 640.5 lies in the shipped box [500, 0, 641, 120], outside the image: a hit
    assert any(r["points_in_box"] for r in kept)
    assert len(loaded.notes) == 1 and "clipped" in loaded.notes[0]


def test_where2place_answers_unit_or_pixel_per_number_on_mask_above_zero(tmp_path):
    grey = np.zeros((A.H, A.W), dtype=np.uint8)
    grey[150:300, 200:400] = 1  # a faint JPEG level still counts for Embodied-R1 (> 0)
    grey[230:250, 300:340] = 255
    grey[470:480, 630:640] = 90
    mask = Image.fromarray(grey, mode="L")
    answers = A.WHERE2PLACE + A.WHERE2PLACE_STOPS
    samples = [Sample(id=f"w{i}", suite="where2place", task="point", images=(ImageRef(data=_png()),),
                      width=A.W, height=A.H, instruction="x", region=Region(mask=grey, size=(A.W, A.H)))
               for i in range(len(answers))]
    outcomes = [ref.where2place(raw, Image.new("RGB", (A.W, A.H)), mask, tmp_path) for raw in answers]
    _check_points(samples, answers, outcomes, "points_in_mask")
    assert len(A.WHERE2PLACE) >= 40 and "stopped" in {o for o, _ in outcomes}


def _trace_samples(n: int) -> list[Sample]:
    image = ImageRef(data=_png())
    return [Sample(id=f"t{i:02d}", suite="vabench-visualtrace", task="trace", images=(image,), width=A.W,
                   height=A.H, instruction="x", trace=np.array(A.GT_TRACE, dtype=float)) for i in range(n)]


def test_trace_answers_rmse_mae_and_drops_as_embodied_r1_computes_them(tmp_path):
    samples = _trace_samples(len(A.TRACES))
    image = Image.open(io.BytesIO(_png())).convert("RGB")
    outcomes = [ref.vabench_trace(raw, A.GT_TRACE, image.copy(), s.id, tmp_path)
                for raw, s in zip(A.TRACES, samples, strict=True)]
    kept, recs = [], []
    for sample, raw, (outcome, theirs) in zip(samples, A.TRACES, outcomes, strict=True):
        mine = _ours(sample, raw)
        recs.append(_Rec(sample, mine))
        if outcome == "kept" and theirs["rmse"] is not None:
            kept.append(theirs)
            assert mine.counted and mine.status == "ok", (raw, mine)
            assert mine.metrics["rmse"] == pytest.approx(theirs["rmse"], rel=1e-9, abs=1e-6), raw
            assert mine.metrics["mae"] == pytest.approx(theirs["mae"], rel=1e-9, abs=1e-6), raw
        else:  # dropped by the script, or kept without an RMSE (not among its valid samples)
            assert not mine.counted and mine.reason.startswith("dropped: "), (raw, mine)
    rmse, mae, valid = ref.trace_means([t for o, t in outcomes if o == "kept"])
    summary = summarize(recs, EMBODIED_R1)["vabench-visualtrace"]
    assert summary["rmse"]["value"] == pytest.approx(rmse, rel=1e-12, abs=1e-6)
    assert summary["mae"]["value"] == pytest.approx(mae, rel=1e-12, abs=1e-6)
    assert summary["rmse"]["n"] == valid == len(kept)
    assert len(A.TRACES) >= 40 and 8 <= len(A.TRACES) - valid


_NONFINITE_POINT = ("a NaN or infinite point makes Embodied-R1's RMSE NaN or inf and its average with it; "
                    "vabench leaves the sample out instead")
_OVERFLOW = "Embodied-R1's RMSE overflows to inf and its average with it; vabench leaves the sample out"


def test_traces_embodied_r1_keeps_with_an_infinite_average_are_dropped_and_say_so(tmp_path):
    samples = _trace_samples(len(A.TRACES_NONFINITE))
    image = Image.open(io.BytesIO(_png())).convert("RGB")
    why = [_NONFINITE_POINT, _NONFINITE_POINT, _OVERFLOW]  # NaN, Infinity, 1e200 (finite, squared to inf)
    for sample, raw, because in zip(samples, A.TRACES_NONFINITE, why, strict=True):
        outcome, theirs = ref.vabench_trace(raw, A.GT_TRACE, image.copy(), sample.id, tmp_path)
        assert outcome == "kept" and not math.isfinite(theirs["rmse"])  # its average would be NaN / inf
        mine = _ours(sample, raw)
        assert not mine.counted
        assert mine.reason == f"dropped: {because}: Embodied-R1's script drops the sample"


def test_embodied_r1_reads_the_raw_text_not_vabenchs_parse():
    """The answer vabench's own parser made is ignored: only the raw text counts."""
    sample = _trace_samples(1)[0]
    lenient = Answer(trace=np.array(A.GT_TRACE, dtype=float))
    assert score_sample(sample, lenient, EMBODIED_R1, raw="[[100, 100], [440, 360]]").counted is False
    point = Sample(id="p", suite="vabench-point", task="point", images=sample.images, width=A.W, height=A.H,
                   instruction="x", region=Region(boxes=[A.BOX]))
    got = score_sample(point, Answer(points=np.array([[250.0, 200.0]])), EMBODIED_R1,
                       raw="<answer>\n<point>[[250, 200]]</point></answer>")
    assert got.metrics == {"accuracy": 0.0, "hits": 0.0, "n_points": 0.0} and got.status == "parse_failure"


def test_reference_reading_anchors():
    """Anchors for the reference's reading, checked by hand against the scripts."""
    assert ref._answer("<answer>\nx</answer>") == "" and ref._answer("<answer> x </answer><answer>y</answer>") == "x"
    assert ref._points("[[1, 2]]") == [] and ref._points("<point>[[1, 2], [3 4]]</point>") == [[1.0, 2.0]]
    assert ref._points("<point>[['1', 2]]</point>") == [["1", 2]]
    assert math.isnan(ref._points("<point>[[NaN, 2]]</point>")[0][0])
