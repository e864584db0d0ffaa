"""RoI calibration: the YOLOv3-tiny of Tab. 1, its decoding and NMS, the locators and roi_hit_rate."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Sample, SampleMeta
from benchbench.metrics.roi import points_inside, roi_hit_rate
from benchbench.nn.yolov3_tiny import DEFAULT_ANCHORS, YoloV3Tiny, decode, nms, yolo_loss
from benchbench_plugins.roi.yolov3_tiny import SHIPPED_WEIGHTS


def conv_bn(k: int, cin: int, cout: int) -> int:
    """Parameters of a bias-free conv followed by batch norm (γ and β)."""
    return k * k * cin * cout + 2 * cout


def test_parameter_count_is_that_of_tab1() -> None:
    expected = (
        conv_bn(3, 3, 16)  # 0
        + conv_bn(3, 16, 32)  # 2
        + conv_bn(3, 32, 64)  # 4
        + conv_bn(3, 64, 128)  # 6
        + conv_bn(3, 128, 256)  # 8
        + conv_bn(3, 256, 512)  # 10
        + conv_bn(3, 512, 1024)  # 12
        + conv_bn(1, 1024, 256)  # 13
        + conv_bn(3, 256, 512)  # 14
        + (512 * 18 + 18)  # 15: prediction conv with bias, 3 anchors × (4 box + objectness + 1 class)
        + conv_bn(1, 256, 128)  # 18, fed by route 13
        + conv_bn(3, 128 + 256, 256)  # 21, fed by route 19 (upsampled 128) + 8 (256)
        + (256 * 18 + 18)  # 22
    )
    assert expected == 8_669_876
    assert sum(p.numel() for p in YoloV3Tiny().parameters()) == expected


def test_two_scales_of_18_maps_at_416() -> None:
    heads = YoloV3Tiny().eval()(torch.zeros(1, 3, 416, 416))
    assert [tuple(h.shape) for h in heads] == [(1, 18, 13, 13), (1, 18, 26, 26)]


def test_decode_places_a_box_in_its_cell() -> None:
    anchors = torch.tensor(DEFAULT_ANCHORS, dtype=torch.float32)
    coarse, fine = torch.full((1, 18, 13, 13), -10.0), torch.full((1, 18, 26, 26), -10.0)
    # Anchor 1 of the coarse scale (anchor index 4: 135×169), cell column 7, row 5: centre offsets 0.5, size ×1.
    coarse[0, 6:10, 5, 7] = 0.0
    coarse[0, 10:12, 5, 7] = 10.0
    candidates = decode([coarse, fine], anchors, [(3, 4, 5), (0, 1, 2)])[0].numpy()
    best = candidates[np.argmax(candidates[:, 4])]
    np.testing.assert_allclose(best[:4], [7.5 * 32, 5.5 * 32, 135, 169], rtol=1e-5)
    assert best[4] > 0.99


def test_nms_keeps_the_best_of_overlapping_boxes_and_drops_weak_ones() -> None:
    boxes = np.array([[100, 100, 50, 50, 0.9], [104, 102, 50, 50, 0.8], [300, 300, 40, 40, 0.7], [50, 50, 10, 10, 0.1]])
    kept = nms(boxes, score_threshold=0.25, iou_threshold=0.45)
    np.testing.assert_array_equal(kept[:, 4], [0.9, 0.7])
    assert len(nms(boxes, score_threshold=0.95, iou_threshold=0.45)) == 0


def test_loss_is_small_for_the_right_prediction_and_large_for_a_wrong_one() -> None:
    anchors = torch.tensor(DEFAULT_ANCHORS, dtype=torch.float32)
    masks = [(3, 4, 5), (0, 1, 2)]
    target = torch.tensor([[7.5 * 32, 5.5 * 32, 135.0, 169.0]])

    def heads(row: int, col: int) -> list[torch.Tensor]:
        coarse, fine = torch.full((1, 18, 13, 13), -10.0), torch.full((1, 18, 26, 26), -10.0)
        coarse[0, 6:10, row, col] = 0.0
        coarse[0, 10:12, row, col] = 10.0
        return [coarse, fine]

    right = float(yolo_loss(heads(5, 7), target, anchors, masks))
    wrong = float(yolo_loss(heads(9, 2), target, anchors, masks))
    # The floor of the centre-offset BCE at offset 0.5 is 2·ln 2 ≈ 1.39.
    assert right < 1.6 and wrong > 10


def test_hit_rate_counts_frames_with_all_three_points_inside() -> None:
    boxes = np.array([[100, 100, 256, 256]] * 3)
    points = np.array([
        [[100, 100], [355, 355], [200, 200]],  # corners of the crop's pixel centres: inside
        [[100, 100], [355.5, 200], [200, 200]],  # one point half a pixel beyond: outside
        [[150, 150], [np.nan, np.nan], [200, 200]],  # an unknown point is not inside
    ], dtype=np.float32)
    np.testing.assert_array_equal(points_inside(points, boxes), [True, False, False])
    assert roi_hit_rate(points, boxes) == pytest.approx(1 / 3)


def full_frame(points: np.ndarray | None, roi_box: tuple[int, int, int, int] | None = None, sequence: str | None = None) -> Sample:
    """A blank 1920×1080 frame with points and meta."""
    meta = SampleMeta(source="frame", mm_per_px=0.78, roi_box=roi_box, sequence=sequence)
    return Sample(np.zeros((1080, 1920, 3), np.uint8), points, meta)


POINTS = np.array([[1000, 700], [990, 730], [1080, 730]], dtype=np.float32)


def test_ground_truth_box_is_the_datasets_or_centred_on_the_points() -> None:
    roi = build_plugin("roi", {"name": "ground_truth"})
    assert roi.box(full_frame(POINTS, roi_box=(900, 600, 256, 256))) == (900, 600, 256, 256)
    x, y, w, h = roi.box(full_frame(POINTS))
    assert (w, h) == (256, 256) and abs(x + 127.5 - 1035) <= 0.5 and abs(y + 127.5 - 715) <= 0.5
    # Near the frame's border the box is kept inside the frame.
    assert roi.box(full_frame(POINTS - np.float32([980, 0]))) == (0, 588, 256, 256)


def test_ground_truth_calibration_fixes_one_box_for_a_sequence() -> None:
    roi = build_plugin("roi", {"name": "ground_truth"})
    roi.calibrate([full_frame(POINTS, sequence="s"), full_frame(POINTS + np.float32([10, 0]), sequence="s")])
    later = full_frame(POINTS + np.float32([40, 0]), sequence="s")
    assert roi.box(later) == (912, 588, 256, 256)


def test_fixed_box_from_config_or_the_sequences_meta() -> None:
    roi = build_plugin("roi", {"name": "fixed", "box": [10, 20, 256, 256]})
    assert roi.box(full_frame(POINTS)) == (10, 20, 256, 256)
    roi.calibrate([full_frame(None, roi_box=(500, 400, 256, 256))])
    assert roi.box(full_frame(None)) == (500, 400, 256, 256)
    ignoring = build_plugin("roi", {"name": "fixed", "box": [10, 20, 256, 256], "use_meta": False})
    ignoring.calibrate([full_frame(None, roi_box=(500, 400, 256, 256))])
    assert ignoring.box(full_frame(None)) == (10, 20, 256, 256)
    with pytest.raises(ValueError, match="box"):
        build_plugin("roi", {"name": "fixed", "box": [1, 2, 3]})


def test_shipped_weights_are_small_and_give_a_crop_box_inside_the_frame() -> None:
    assert SHIPPED_WEIGHTS.exists() and SHIPPED_WEIGHTS.stat().st_size < 20 * 2**20
    roi = build_plugin("roi", {"name": "yolov3_tiny"})
    assert roi.fingerprint()
    frame = np.random.default_rng(0).integers(0, 255, (1080, 1920, 3), dtype=np.uint8)
    x, y, w, h = roi.box(Sample(frame, None, SampleMeta(source="noise", mm_per_px=0.78)))
    assert (w, h) == (256, 256) and 0 <= x <= 1920 - 256 and 0 <= y <= 1080 - 256


def drawn_frames(n: int, seed: int) -> dict[str, np.ndarray]:
    """Full frames resized to 416 with a dark wheel above a bright rail head at random places, and their points."""
    import cv2

    from benchbench.nn.yolov3_tiny import resize_frame

    rng = np.random.default_rng(seed)
    images, points = [], []
    for _ in range(n):
        frame = rng.integers(60, 120, (1080, 1920, 3), dtype=np.uint8)
        cx, cy = rng.uniform(400, 1500), rng.uniform(380, 780)
        cv2.rectangle(frame, (int(cx - 10), int(cy)), (int(cx + 80), 1079), (215, 215, 215), -1)
        cv2.circle(frame, (int(cx + 20), int(cy - 200)), 200, (25, 25, 25), -1)
        points.append([[cx - 5, cy - 5], [cx - 10, cy + 20], [cx + 80, cy + 20]])
        images.append(resize_frame(frame))
    return {"images": np.stack(images), "keypoints": np.float32(points), "frame_wh": np.tile(np.float32([1920, 1080]), (n, 1))}


@pytest.mark.slow
def test_training_learns_drawn_contact_areas_and_resumes(tmp_path, monkeypatch) -> None:
    import benchbench.training.roi as train_roi

    splits = {"train": drawn_frames(48, seed=0), "val": drawn_frames(16, seed=1)}
    monkeypatch.setattr(train_roi, "cached_split", lambda config, split: splits[split])
    config = train_roi.roi_config([f"run_dir={tmp_path}", f"export={tmp_path / 'w.pt'}", "epochs=5", "batch=8"])
    result = train_roi.train(config)
    assert result["best_val_hit_rate"] >= 0.9
    roi = build_plugin("roi", {"name": "yolov3_tiny", "weights": str(tmp_path / "w.pt")})
    assert roi.fingerprint()
    again = train_roi.train(config)
    assert again["history"] == result["history"]  # resumed at the end: nothing retrained


def test_the_shipped_weights_are_a_checkpoint_of_the_detectors_format() -> None:
    from benchbench.nn.checkpoints import checkpoint_meta, read_checkpoint

    meta = checkpoint_meta(read_checkpoint(SHIPPED_WEIGHTS))
    assert (meta.plugin, meta.axis, meta.input_shape) == ("yolov3_tiny", "roi", (3, 416, 416))
    assert meta.network_class == "benchbench.nn.yolov3_tiny.YoloV3Tiny"
    assert meta.config["anchors"] == [list(a) for a in DEFAULT_ANCHORS] and meta.storage_dtype == "float16"


@pytest.mark.slow
def test_a_run_folder_of_other_options_is_refused_and_kept(tmp_path, monkeypatch) -> None:
    import benchbench.training.roi as train_roi

    splits = {"train": drawn_frames(8, seed=0), "val": drawn_frames(4, seed=1)}
    monkeypatch.setattr(train_roi, "cached_split", lambda config, split: splits[split])
    base = [f"run_dir={tmp_path}", f"export={tmp_path / 'w.pt'}", "batch=8"]
    train_roi.train(train_roi.roi_config([*base, "epochs=1"]))
    last = (tmp_path / "last.pt").read_bytes()
    with pytest.raises(SystemExit, match=r"last.pt was trained with other options; pass resume=false"):
        train_roi.train(train_roi.roi_config([*base, "epochs=2"]))
    assert (tmp_path / "last.pt").read_bytes() == last
    splits["val"] = drawn_frames(4, seed=2)
    with pytest.raises(SystemExit, match=r"last.pt is for roi 'yolov3_tiny' on other data"):
        train_roi.train(train_roi.roi_config([*base, "epochs=1"]))
    result = train_roi.train(train_roi.roi_config([*base, "epochs=1", "resume=false"]))
    assert result["best_epoch"] == 1


@pytest.mark.slow
def test_shipped_weights_hit_99_percent_of_synthetic_test_frames() -> None:
    dataset = build_plugin("dataset", {"name": "synthetic_stills", "split": "test", "kind": "full"})
    roi = build_plugin("roi", {"name": "yolov3_tiny"})
    points, boxes = [], []
    for sample in dataset:
        points.append(sample.keypoints)
        boxes.append(roi.box(sample))
    assert roi_hit_rate(np.stack(points), np.asarray(boxes)) >= 0.99
