"""Camera image -> crop-row mask -> central row: the detector the CLI, benchmarks and nodes share."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..params import check, param
from ..segmentation.infer import load_segmenter
from .baseline_exg import detect_exg
from .curved import with_near_field
from .detection import RowDetection
from .eor import EndOfRowFilter, EorParams
from .scan import ScanParams, prepare_mask, triangle_scan
from .tracking import RowTracker, TrackParams

#: what turns a frame into a row: the U-Net + triangle scan, the ExG baseline, or the triangle scan
#: on masks handed in (``process_mask``: a mask topic, label files, the simulator's true mask)
DETECTORS = ("unet", "exg", "mask")

#: Row refit band for network masks [px]. Measured on CRDLD v1 val with the shipped model
#: (docs/perception.md): eps_paper 94.67 % vs 94.05 % for the paper's scan, median errors
#: 0.85 deg / 5.6 px vs 0.86 deg / 6.1 px, eps_fixed equal. Masks given as files (ground truth)
#: are read by the paper's scan unless asked otherwise.
UNET_REFINE_PX = 4.0

#: Anchor peaks of the nodes' scan: the paper's argmax anchor takes the strongest column of the
#: top band, which a neighbour wins when the central row bends or slants through the band (a
#: curved field's row start: the neighbour's column sum 58.6 against 51.8, its line score 196
#: against 368, and the robot drove onto it); with 2 the line nearest W/2 among the strong ones.
NODES_ANCHOR_PEAKS = 2


BACKENDS = ("onnx", "torch")


@dataclass
class PerceptionConfig:
    """Which detector runs and how (one typed config for CLI and nodes)."""

    detector: str = param("unet", "'unet' (segmentation + triangle scan), 'exg' (baseline) or "
                                  "'mask' (the scan on masks given to process_mask)",
                          choices=DETECTORS)
    model: str | None = param(None, "model folder or file; None: the shipped model", "path",
                              kind=str, optional=True)
    backend: str = param("onnx", "inference backend: 'onnx' (ONNX Runtime, CPU) or 'torch' "
                                 "(needs torch and model.pt)", choices=BACKENDS)
    threads: int = param(2, "inference threads", "threads", lo=1, hi=64)
    # the nodes' scan: the measured refit, and the wide search for rows seen at a large heading
    scan: ScanParams = field(default_factory=lambda: ScanParams(refine_px=UNET_REFINE_PX,
                                                                wide_search=True,
                                                                anchor_peaks=NODES_ANCHOR_PEAKS))
    track: TrackParams | None = field(default_factory=TrackParams)  # None: every frame on its own

    def __post_init__(self):
        check(self)


class RowPerception:
    """Stateful per-camera perception: segmentation (or ExG), triangle scan, EOR filter."""

    def __init__(self, config: PerceptionConfig | None = None, eor: EorParams | None = None):
        self.config = cfg = config or PerceptionConfig()
        self.segmenter = None
        if cfg.detector == "unet":
            self.segmenter = load_segmenter(cfg.model, cfg.backend, cfg.threads)
        self.eor = EndOfRowFilter(eor)
        self.tracker = RowTracker(cfg.track, cfg.scan) if cfg.track is not None else None

    def detect_image(self, bgr: np.ndarray) -> tuple[np.ndarray, RowDetection]:
        """One frame, no sequence state: (mask, detection)."""
        if self.config.detector == "mask":
            raise ValueError("the 'mask' detector scans masks (process_mask), not images")
        if self.segmenter is None:
            det, debug = detect_exg(bgr, return_debug=True)
            return prepare_mask(debug.mask), det
        mask = self.segmenter(bgr)
        return mask, self.detect_mask(mask)

    def detect_mask(self, mask: np.ndarray) -> RowDetection:
        """The triangle scan; with the wide search (the nodes' scan) also the near-field search
        of a curved row (``curved.with_near_field``) where the scan finds no good row (a row's
        end in view too while no row is tracked: an acquisition)."""
        det = triangle_scan(mask, self.config.scan)
        if self.config.scan.wide_search:
            tracking = self.tracker is None or self.tracker.active
            det = with_near_field(mask, det, self.config.scan, tracking)
        return det

    def _track(self, mask: np.ndarray, det: RowDetection) -> RowDetection:
        det = self.eor.update(det)
        if self.tracker is None:
            return det
        return self.tracker.update(prepare_mask(mask), det)

    def process(self, bgr: np.ndarray) -> tuple[np.ndarray, RowDetection]:
        """One frame of a sequence: the filtered end of row and the tracked row (raw_*: this
        frame's own scan)."""
        mask, det = self.detect_image(bgr)
        return mask, self._track(mask, det)

    def process_mask(self, mask: np.ndarray) -> RowDetection:
        return self._track(mask, self.detect_mask(mask))

    def reset(self) -> None:
        """Forget the end-of-row state and the row track (call between rows)."""
        self.eor.reset()
        if self.tracker is not None:
            self.tracker.reset()


def model_description(perception: RowPerception) -> str:
    seg = perception.segmenter
    if seg is None:
        return "ExG baseline" if perception.config.detector == "exg" else "triangle scan on masks"
    return f"U-Net ({seg.backend}, {Path(seg.path).name}, input {seg.input_size})"
