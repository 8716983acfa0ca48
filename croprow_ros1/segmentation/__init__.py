"""Crop-row line segmentation: U-Net training (torch) and inference (ONNX Runtime by default).

Importing this package does not import torch; only ``model``, ``train``, ``export`` and the
torch backend do.
"""
