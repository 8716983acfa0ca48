"""Per-image channel standardisation and the stronger augmentation (labels follow the geometry)."""

import numpy as np
import pytest

from croprow_ros1.evaluation.ground_truth import central_row_from_label
from croprow_ros1.perception.imageio import list_images, read_color, read_gray
from croprow_ros1.segmentation import preprocess as pp
from croprow_ros1.segmentation.dataset import AugmentParams, augment, load_crdld


def test_image_norm_removes_white_balance_exposure_and_contrast(crdld_dir):
    bgr = read_color(list_images(crdld_dir / "image")[0])
    rgb = pp.resize_rgb(bgr, 256).astype(np.float32)
    shifted = np.clip((rgb - rgb.mean((0, 1))) * [0.5, 0.6, 0.4] + [150, 120, 60], 0, 255)  # cast + flat
    a, b = pp.to_tensor(rgb, "image"), pp.to_tensor(shifted, "image")
    assert np.abs(a - b).mean() < 0.05
    # the fixed norm keeps the shift: the network would see other colours
    assert np.abs(pp.to_tensor(rgb, "fixed") - pp.to_tensor(shifted, "fixed")).mean() > 0.3
    # standardised to CRDLD's channel statistics
    z = pp.standardize_channels(rgb)
    assert np.allclose(z.mean((0, 1)), pp.CRDLD_MEAN, atol=0.5)
    assert np.allclose(z.std((0, 1)), pp.CRDLD_STD, atol=0.5)


def test_image_norm_does_not_stretch_a_flat_image():
    flat = np.full((64, 64, 3), 90.0) + np.random.default_rng(0).normal(0, 1, (64, 64, 3))
    z = pp.standardize_channels(flat)
    assert z.std() < 40.0 / pp.MIN_CHANNEL_STD * 1.5  # noise sd 1 stretched by at most 40 / MIN_STD
    assert np.isfinite(z).all()
    assert np.isfinite(pp.standardize_channels(np.zeros((8, 8, 3)))).all()


def test_norm_in_config_and_old_models_read_as_fixed(tmp_path):
    torch = pytest.importorskip("torch")  # training extras (Python 3.11)

    from croprow_ros1.segmentation.export import load_checkpoint
    from croprow_ros1.segmentation.model import UNet, UNetConfig

    assert UNetConfig().norm == "image"
    with pytest.raises(ValueError):
        UNetConfig(norm="other")
    with pytest.raises(ValueError):
        pp.to_tensor(np.zeros((8, 8, 3), np.uint8), "other")
    cfg = UNetConfig(base_width=4, depth=2, input_size=64)
    old = {k: v for k, v in cfg.to_dict().items() if k != "norm"}  # a checkpoint from before the norm
    torch.save({"model": UNet(cfg).state_dict(), "config": old}, tmp_path / "old.pt")
    model, _ = load_checkpoint(tmp_path / "old.pt")
    assert model.config.norm == "fixed"


def test_augmentation_moves_the_label_with_the_image(crdld_dir):
    data = load_crdld([crdld_dir], 256)
    rng = np.random.default_rng(3)
    only_geometry = AugmentParams(hflip=0.0, camera=1.0, affine=0.0, line_width=0.0, clean=1.0, blur=0.0,
                                  resolution=0.0, jpeg=0.0, noise=0.0)
    for i in range(len(data.images)):
        img, lab = augment(data.images[i], data.labels[i], rng, only_geometry)
        assert img.shape == (256, 256, 3) and lab.shape == (256, 256)
        assert 0 <= lab.min() and lab.max() <= 1 and np.isfinite(img).all()
        # the label still marks the crop rows: the image is greener on the label's lines
        on, off = lab > 0.5, lab < 0.05
        exg = 2 * img[..., 1] - img[..., 0] - img[..., 2]
        assert exg[on].mean() > exg[off].mean()
    full = AugmentParams()
    for _ in range(20):
        img, lab = augment(data.images[0], data.labels[0], rng, full)
        assert img.dtype == np.float32 and 0 <= img.min() and img.max() <= 255


def test_camera_pose_redraw_keeps_views_the_recording_holds():
    """min_camera_zoom: a low camera pitched down needs ground the recording never held, so the
    fitted view is a small crop blown up; such poses are redrawn. 0 (default) draws as before."""
    from croprow_ros1.evaluation.camera import camera_homography
    from croprow_ros1.segmentation.dataset import _camera_pose, camera_fit_zoom

    assert camera_fit_zoom(256, 1.0, 0.0, 0.0) == pytest.approx(1.0)
    assert camera_fit_zoom(256, 0.5, 12.0, 0.0) < 0.1          # the blur of a 13-px crop
    assert 0.5 < camera_fit_zoom(256, 0.65, 0.0, 0.0) < 0.65   # the suite's height x0.65
    wide = AugmentParams(height_range=(0.5, 2.0), max_tilt_deg=12.0, max_roll_deg=7.0)
    rng = np.random.default_rng(0)
    zooms = []
    for _ in range(300):
        m = _camera_pose(256, rng, wide)
        zooms.append(np.linalg.norm(m[:, 0]) / np.linalg.norm(camera_homography(256)[:, 0]))
    assert min(zooms) < 0.2                                   # without the rule: blown-up crops
    kept = AugmentParams(height_range=(0.5, 2.0), max_tilt_deg=12.0, max_roll_deg=7.0, min_camera_zoom=0.35)
    rng = np.random.default_rng(0)
    heights = []
    for _ in range(300):
        r0 = np.random.default_rng(rng.integers(1 << 30))
        state = r0.bit_generator.state
        m = _camera_pose(256, r0, kept)
        r0.bit_generator.state = state
        for _ in range(20):                                   # replay the accepted draw
            h = float(np.exp(r0.uniform(np.log(0.5), np.log(2.0))))
            t, roll = r0.uniform(-6.0, 12.0), r0.uniform(-7.0, 7.0)
            if camera_fit_zoom(256, h, t, roll) >= 0.35:
                break
        assert m is not None and np.allclose(m, camera_homography(256, h, t, roll))
        heights.append(h)
    assert min(heights) < 0.6 and max(heights) > 1.8           # the range is still used
    # the default (0) consumes exactly one pose draw: c7's augmentation stream is unchanged
    r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
    m = _camera_pose(256, r1, AugmentParams())
    h = float(np.exp(r2.uniform(np.log(0.7), np.log(1.6))))
    t, roll = r2.uniform(-6.0, 7.0), r2.uniform(-7.0, 7.0)
    assert np.allclose(m, camera_homography(256, h, t, roll)) and r1.random() == r2.random()


def test_camera_warp_on_the_large_copy_is_sharper_and_keeps_label_and_draws(crdld_dir):
    """hires: the camera pose is warped on the 2x copy and resized: the same pose (same random
    draws, the same label geometry) but the low camera's close view keeps the recording's detail
    (the S-px copy blown up loses it)."""
    import cv2

    data = load_crdld([crdld_dir], 128, hires=True)
    assert data.hi_images.shape[1:3] == (256, 256) and data.hi_labels.shape[1:] == (256, 256)
    assert load_crdld([crdld_dir], 128).hi_images is None
    low = AugmentParams(hflip=0.5, camera=1.0, affine=0.0, line_width=0.0, clean=1.0, blur=0.0,
                        resolution=0.0, jpeg=0.0, noise=0.0, height_range=(0.6, 0.65), max_tilt_deg=0.0,
                        max_roll_deg=0.0)
    greener = []
    for i in range(len(data.images)):
        r1, r2 = np.random.default_rng(i), np.random.default_rng(i)
        a_img, a_lab = augment(data.images[i], data.labels[i], r1, low)
        big = (data.hi_images[i], data.hi_labels[i])
        b_img, b_lab = augment(data.images[i], data.labels[i], r2, low, big)
        assert r1.random() == r2.random()                   # the same draws
        assert b_img.shape == a_img.shape and b_lab.shape == a_lab.shape
        assert 0 <= b_lab.min() and b_lab.max() <= 1
        assert b_lab.sum() == pytest.approx(a_lab.sum(), rel=0.1)  # the same soft label mass
        # the same lines: the labels overlap as the images do (soft labels, resampled differently)
        assert np.abs(a_lab - b_lab).sum() < 0.35 * (a_lab.sum() + b_lab.sum())
        sharp = [cv2.Laplacian(cv2.cvtColor(x.astype(np.uint8), cv2.COLOR_RGB2GRAY), cv2.CV_64F).var()
                 for x in (a_img, b_img)]
        assert sharp[1] > 1.5 * sharp[0]
        exg = 2 * b_img[..., 1] - b_img[..., 0] - b_img[..., 2]
        greener.append(exg[b_lab > 0.5].mean() - exg[b_lab < 0.05].mean())
    assert np.mean(greener) > 5 and sum(g > 0 for g in greener) >= len(greener) - 1

def test_camera_homography_identity_and_label_row_moves(crdld_dir):
    import cv2

    from croprow_ros1.evaluation.camera import camera_homography, max_tilt_up_deg, warp_camera

    assert np.allclose(camera_homography(512), np.eye(3), atol=1e-9)
    with pytest.raises(ValueError):
        camera_homography(512, tilt_deg=-(max_tilt_up_deg() + 1))
    with pytest.raises(ValueError):
        camera_homography(512, height_scale=0)
    lab = read_gray(list_images(crdld_dir / "label")[0])
    lab = (cv2.resize(lab, (512, 512), interpolation=cv2.INTER_NEAREST) > 127).astype(np.uint8)
    gt = central_row_from_label(lab)
    rolled = warp_camera(lab.astype(np.float32), camera_homography(512, roll_deg=6.0)) > 0.5
    gt_r = central_row_from_label(rolled.astype(np.uint8))
    assert abs(gt_r.heading_error_deg - gt.heading_error_deg) > 2.0  # the row turned with the camera


def test_row_end_clears_the_label_and_the_crop_above_the_cut(crdld_dir):
    """The rows end in view: above the cut the label is empty and no plant is left (the image is
    less green there than the rows below were), below the ramp image and label are untouched."""
    data = load_crdld([crdld_dir], 256)
    assert AugmentParams().row_end == 0.0  # off unless asked for
    only = AugmentParams(hflip=0.0, camera=0.0, affine=0.0, line_width=0.0, clean=1.0, blur=0.0,
                         resolution=0.0, jpeg=0.0, noise=0.0, row_end=1.0, row_end_range=(0.4, 0.4))
    y_c = round(0.4 * 256)
    for i in range(len(data.images)):
        src, lab0 = data.images[i].astype(np.float32), data.labels[i].astype(np.float32) / 255
        img, lab = augment(data.images[i], data.labels[i], np.random.default_rng(i), only)
        assert lab[:y_c].max() == 0.0 and lab0[:y_c].max() > 0.5
        np.testing.assert_array_equal(lab[y_c:], lab0[y_c:])
        np.testing.assert_allclose(img[y_c + 3:], src[y_c + 3:], atol=1e-4)
        exg = lambda a: 2 * a[..., 1] - a[..., 0] - a[..., 2]  # noqa: E731
        on_rows = lab0[:y_c] > 0.5
        assert exg(img[:y_c])[on_rows].mean() < exg(src[:y_c])[on_rows].mean() - 5
        assert (exg(img[:y_c]) > 30).mean() < 0.02  # no green plant left above the cut
        assert np.isfinite(img).all() and 0 <= img.min() and img.max() <= 255
    # off: the same draw gives the image without the cut
    img, lab = augment(data.images[0], data.labels[0], np.random.default_rng(0),
                       AugmentParams(**{**only.__dict__, "row_end": 0.0}))
    np.testing.assert_allclose(lab, data.labels[0] / 255, atol=1e-6)


def test_jpeg_at_camera_resolution_is_milder_per_pixel_and_the_default_is_unchanged(crdld_dir):
    """--aug-jpeg-scale: the JPEG is made at 1-x times the training size and scaled back, like a
    camera's JPEG at its own resolution (8x8 blocks smaller than the network's pixels), so at the
    same quality it departs less from the clean image than a JPEG made at the training size;
    jpeg_scale_max 1 (the default) draws and gives exactly what it always did."""
    import cv2

    data = load_crdld([crdld_dir], 256)
    only = dict(hflip=0.0, camera=0.0, affine=0.0, line_width=0.0, clean=1.0, blur=0.0,
                resolution=0.0, noise=0.0, jpeg=1.0, jpeg_quality=(10, 10))
    assert AugmentParams().jpeg_scale_max == 1.0 and AugmentParams().jpeg_quality == (8, 90)
    for i in range(len(data.images)):
        src = data.images[i]
        at_size, _ = augment(src, data.labels[i], np.random.default_rng(i), AugmentParams(**only))
        ok, buf = cv2.imencode(".jpg", src, [cv2.IMWRITE_JPEG_QUALITY, 10])
        assert ok
        np.testing.assert_array_equal(at_size, cv2.imdecode(buf, cv2.IMREAD_UNCHANGED))
        scaled, lab = augment(src, data.labels[i], np.random.default_rng(i),
                              AugmentParams(**only, jpeg_scale_max=4.0))
        assert scaled.shape == src.shape and np.isfinite(scaled).all()
        ref = src.astype(np.float32)
        err_scaled, err_at_size = (float(np.abs(a - ref).mean()) for a in (scaled, at_size))
        assert 0.0 < err_scaled < err_at_size
        np.testing.assert_allclose(lab, data.labels[i] / 255, atol=1e-6)  # the label is untouched


def test_sensor_chain_is_another_cameras_transport_and_off_by_default(crdld_dir):
    """--aug-sensor: the frame delivered at another size and aspect and JPEG-compressed there, then
    resized back. A small, strongly compressed sensor departs from the clean frame more than a
    large, mildly compressed one (the same quality at more pixels per plant); the label is untouched;
    sensor 0 (the default) draws nothing extra: the default's augmentation is unchanged."""
    import cv2

    from croprow_ros1.segmentation.dataset import _sensor

    data = load_crdld([crdld_dir], 256)
    only = dict(hflip=0.0, camera=0.0, affine=0.0, line_width=0.0, clean=1.0, blur=0.0, noise=0.0,
                resolution=0.0, jpeg=0.0)
    for i in range(len(data.images)):
        src = data.images[i]
        ref = src.astype(np.float32)
        # off: exactly the clean frame, and the draws of the rest of the pipeline are the same
        off, _ = augment(src, data.labels[i], np.random.default_rng(i), AugmentParams(**only))
        np.testing.assert_array_equal(off, ref)
        # ... with every step off, the draws are the 9 decisions (mirror, camera, affine, line
        # width, clean, blur, resolution, noise, jpeg): none for the sensor chain
        r_aug, r_ref = np.random.default_rng(i), np.random.default_rng(i)
        augment(src, data.labels[i], r_aug, AugmentParams(**only))
        r_ref.random(9)
        assert r_aug.random() == r_ref.random()
        errs = []
        for side, q in (((0.5, 0.5), (10, 10)), ((2.0, 2.0), (90, 90))):
            p = AugmentParams(**only, sensor=1.0, sensor_side=side, sensor_aspect=(0.75, 0.75),
                              sensor_jpeg=1.0, sensor_jpeg_quality=q)
            out, lab = augment(src, data.labels[i], np.random.default_rng(i), p)
            assert out.shape == src.shape and np.isfinite(out).all()
            assert 0 <= out.min() and out.max() <= 255
            np.testing.assert_allclose(lab, data.labels[i] / 255, atol=1e-6)
            errs.append(float(np.abs(out - ref).mean()))
        assert errs[1] < errs[0]
        assert errs[1] > 0.0
        # the small sensor is exactly: area-resize to 128 x 96, JPEG 10 there, linear back
        small = cv2.resize(ref, (128, 96), interpolation=cv2.INTER_AREA)
        ok, buf = cv2.imencode(".jpg", np.clip(small, 0, 255).astype(np.uint8),
                               [cv2.IMWRITE_JPEG_QUALITY, 10])
        assert ok
        want = cv2.resize(cv2.imdecode(buf, cv2.IMREAD_UNCHANGED).astype(np.float32), (256, 256),
                          interpolation=cv2.INTER_LINEAR)
        got = _sensor(ref, np.random.default_rng(0), AugmentParams(
            sensor_side=(0.5, 0.5), sensor_aspect=(0.75, 0.75), sensor_jpeg=1.0,
            sensor_jpeg_quality=(10, 10)))
        np.testing.assert_allclose(got, want, atol=1e-3)
