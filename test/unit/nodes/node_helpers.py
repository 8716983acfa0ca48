"""Helpers shared by the node tests (not a test module)."""

from pathlib import Path

FIXTURES = Path(__file__).resolve().parents[2] / 'fixtures' / 'crdld'


def tiny_onnx_model(folder: Path) -> Path:
    """An untrained tiny U-Net exported to ONNX (random weights: only the contract matters)."""
    import torch

    from croprow_ros1.segmentation.export import export_onnx
    from croprow_ros1.segmentation.model import UNet, UNetConfig

    torch.manual_seed(0)
    cfg = UNetConfig(base_width=4, depth=2, input_size=64, stem_stride=2)
    ckpt = folder / 'model.pt'
    torch.save({'model': UNet(cfg).state_dict(), 'config': cfg.to_dict()}, ckpt)
    return export_onnx(ckpt, folder / 'model.onnx')
