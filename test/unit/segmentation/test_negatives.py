"""Hard negatives of the training (``segmentation.train.negative_images``): images without a row to
follow, trained on with empty labels (needs torch: training extras, Python 3.11)."""
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("torch")

from croprow_ros1.segmentation.train import NEGATIVE_BLUR_SIGMA, negative_images


def _striped(n=4, size=128):
    """Training frames with sharp vertical rows: 3 px green stripes every 8 px on brown soil."""
    img = np.zeros((n, size, size, 3), np.uint8)
    img[:] = (120, 80, 50)
    for x in range(0, size, 8):
        img[:, :, x:x + 3] = (40, 200, 40)
    return SimpleNamespace(images=img)


def _row_contrast(img):
    """Spread of the green channel across the columns of the middle image row."""
    return float(img[img.shape[0] // 2, :, 1].astype(float).std())


def _contrast(img):
    """Spread of the green channel over the whole image."""
    return float(img[..., 1].astype(float).std())


def test_blurred_negatives_are_training_frames_with_the_rows_smeared_out():
    data = _striped()
    sharp = _contrast(data.images[0])
    out = negative_images(data, 12, np.random.default_rng(0), blur=1.0)
    assert out.shape == (12, 128, 128, 3) and out.dtype == np.uint8
    for img in out:
        # sigma >= 0.035 x 128 = 4.5 px over an 8 px period: the stripes almost vanish ...
        assert _contrast(img) < 0.25 * sharp
        # ... and the colour is the frame's mean, not a texture or noise
        assert np.allclose(img.reshape(-1, 3).mean(0), data.images[0].reshape(-1, 3).mean(0), atol=6)


def test_blur_share_sets_how_many_negatives_are_blurred():
    data = _striped()
    out = negative_images(data, 400, np.random.default_rng(1), blur=0.3)
    sharp = _contrast(data.images[0])
    mean = data.images[0].reshape(-1, 3).mean(0)
    blurred = [(_contrast(i) < 0.25 * sharp) and np.allclose(i.reshape(-1, 3).mean(0), mean, atol=6)
               for i in out]
    assert 0.2 < np.mean(blurred) < 0.4


def test_without_blur_the_negatives_are_turned_frames_and_textures():
    data = _striped()
    out = negative_images(data, 6, np.random.default_rng(0))
    turned = out[0::2]
    for img in turned:  # the rows now run across the view: sharp along a column, flat along a row
        assert _row_contrast(img) < 1.0
        assert float(img[:, 64, 1].astype(float).std()) > 50
    assert NEGATIVE_BLUR_SIGMA[0] >= 2.5 * 0.014  # well beyond the shift suite's defocus


@pytest.mark.parametrize("share", [-0.1, 1.5])
def test_blur_share_outside_zero_one_is_refused(share):
    with pytest.raises(ValueError, match="blur share"):
        negative_images(_striped(), 2, np.random.default_rng(0), blur=share)
