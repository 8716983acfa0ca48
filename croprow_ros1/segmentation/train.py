"""Training loop for the crop-row U-Net: BCE + Dice, Adam, cosine schedule, per-epoch val epsilon.

The best epoch is chosen by the validation epsilon score of the full perception (network ->
512x512 probabilities -> triangle scan), not by IoU, which misleads for thin lines.
"""

from __future__ import annotations

import json
import math
import random
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from ..evaluation.ground_truth import LabelError, central_row_from_label
from ..evaluation.metric import row_errors, summarize
from ..evaluation.norow import _MAKERS, SYNTHETIC_KINDS
from ..perception.imageio import find_by_stem, list_images, read_gray
from ..perception.scan import ScanParams, triangle_scan
from .dataset import AugmentParams, augment, batches, load_crdld, target_at
from .export import load_checkpoint
from .model import UNet, UNetConfig, count_parameters
from .preprocess import postprocess, to_tensor


@dataclass
class TrainConfig:
    """Everything that defines a training run (stored in checkpoints and the model card)."""

    data: list[str]
    val: str
    out: str
    model: UNetConfig = field(default_factory=UNetConfig)
    epochs: int = 30
    batch_size: int = 8
    lr: float = 2e-3
    weight_decay: float = 1e-4
    dice_weight: float = 0.5      # loss = BCE + dice_weight * (1 - soft Dice)
    pos_weight: float = 1.0       # BCE weight of line pixels
    seed: int = 0
    threads: int = 2
    max_minutes: float = 0.0      # > 0: stop after this wall time (the best epoch is kept)
    init: str | None = None       # start from these weights (model.pt of the same architecture)
    select: str = "eps_fixed"     # the kept epoch: best val eps_fixed (robust) or eps_paper (it
                                  # divides by the worst errors, so a model whose worst image
                                  # improves scores lower: measured in the model card)
    keep_epochs: bool = False     # also save every epoch's weights as OUT/epoch_N.pt (to choose by
                                  # other measurements than the val score afterwards)
    negatives: float = 0.1        # per epoch, this share (of the training set) of images without a
                                  # row to follow, with empty labels: training frames turned by 90
                                  # degrees and synthetic noise / textures (evaluation.norow)
    negative_blur: float = 0.0    # share of those negatives that are training frames blurred far out
                                  # of focus (sigma NEGATIVE_BLUR_SIGMA x the side: the row is a smear
                                  # no robot may steer by; 2.5 x the strongest defocus of the shift
                                  # suite, 0.014, and more)
    camera_hires: bool = False    # keep the training frames also at 2x the input size and warp the
                                  # camera-pose augmentation there (then resize): a lower or steeper
                                  # camera's view stays as sharp as a real one (same random draws)
    augment: AugmentParams = field(default_factory=AugmentParams)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def loss_fn(logits: torch.Tensor, target: torch.Tensor, cfg: TrainConfig) -> torch.Tensor:
    bce = F.binary_cross_entropy_with_logits(
        logits, target, pos_weight=torch.tensor(cfg.pos_weight) if cfg.pos_weight != 1 else None)
    if cfg.dice_weight <= 0:
        return bce
    p = torch.sigmoid(logits)
    inter = (p * target).sum(dim=(1, 2, 3))
    dice = (2 * inter + 1) / (p.sum(dim=(1, 2, 3)) + target.sum(dim=(1, 2, 3)) + 1)
    return bce + cfg.dice_weight * (1 - dice.mean())


class Validator:
    """Epsilon of the network + triangle scan on a CRDLD-layout folder (GT rows computed once)."""

    def __init__(self, folder: str | Path, input_size: int, scan: ScanParams | None = None,
                 norm: str = "fixed"):
        folder = Path(folder)
        self.norm = norm
        self.cache = load_crdld([folder], input_size)
        self.scan = scan or ScanParams()
        self.gt = []
        for img_path in list_images(folder / "image"):
            try:
                label = read_gray(find_by_stem(folder / "label", img_path.stem))
                self.gt.append(central_row_from_label(label))
            except LabelError:
                self.gt.append(None)

    @torch.no_grad()
    def probabilities(self, model: torch.nn.Module, batch: int = 16) -> list[np.ndarray]:
        model.eval()
        out = []
        for i in range(0, len(self.cache.images), batch):
            x = torch.from_numpy(to_tensor(self.cache.images[i:i + batch], self.norm))
            out.extend(torch.sigmoid(model(x))[:, 0].numpy())
        return out

    def score(self, probs: list[np.ndarray], scan: ScanParams | None = None) -> dict:
        dth, dp = [], []
        for prob, gt in zip(probs, self.gt):
            if gt is None:
                continue
            det = triangle_scan(postprocess(prob), scan or self.scan)
            a, b = row_errors(det, gt)
            dth.append(a)
            dp.append(b)
        return summarize(np.array(dth), np.array(dp))


NEGATIVE_BLUR_SIGMA = (0.035, 0.09)  # Gaussian sigma of the blurred negatives, share of the side


def negative_images(data, n: int, rng: np.random.Generator, blur: float = 0.0) -> np.ndarray:
    """``n`` images (S x S x 3 RGB uint8) that hold no row to follow: a share ``blur`` of them
    training frames blurred far out of focus (sigma NEGATIVE_BLUR_SIGMA x the side), of the rest
    half training frames turned by 90 degrees (the rows run across the view), half synthetic noise
    and textures."""
    if not 0.0 <= blur <= 1.0:
        raise ValueError(f"negative blur share must be in [0, 1], got {blur}")
    size = data.images.shape[1]
    out = np.empty((n, size, size, 3), np.uint8)
    for k in range(n):
        if blur > 0 and rng.random() < blur:
            img = data.images[int(rng.integers(len(data.images)))]
            out[k] = cv2.GaussianBlur(img, (0, 0), float(rng.uniform(*NEGATIVE_BLUR_SIGMA)) * size)
        elif k % 2 == 0:
            img = data.images[int(rng.integers(len(data.images)))]
            out[k] = np.rot90(img, 1 if rng.random() < 0.5 else 3)
        else:
            bgr = _MAKERS[SYNTHETIC_KINDS[int(rng.integers(len(SYNTHETIC_KINDS)))]](rng)
            out[k] = cv2.cvtColor(cv2.resize(bgr, (size, size), interpolation=cv2.INTER_AREA),
                                  cv2.COLOR_BGR2RGB)
    return out


def _batch(data, idx, rng, cfg: TrainConfig, out_size: int, negatives=None):
    xs, ys = [], []
    n = len(data.images)
    for i in idx:
        if i >= n:
            img, lab = augment(negatives[i - n], np.zeros(negatives.shape[1:3], np.uint8), rng, cfg.augment)
        else:
            hires = None if data.hi_images is None else (data.hi_images[i], data.hi_labels[i])
            img, lab = augment(data.images[i], data.labels[i], rng, cfg.augment, hires)
        xs.append(img)
        ys.append(target_at(lab, out_size))
    x = torch.from_numpy(to_tensor(np.stack(xs), cfg.model.norm))
    y = torch.from_numpy(np.stack(ys)[:, None].astype(np.float32))
    return x, y


def train(cfg: TrainConfig, resume: bool = False, log=print) -> dict:
    """Train, validate every epoch, keep the best epoch by ``cfg.select``; returns the history."""
    if cfg.select not in ("eps_fixed", "eps_paper"):
        raise ValueError(f"select must be 'eps_fixed' or 'eps_paper', got {cfg.select!r}")
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(True)  # weight decay drives weights denormal: slow CPU arithmetic
    seed_everything(cfg.seed)
    model = UNet(cfg.model)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    history, start_epoch, best = [], 0, -math.inf
    rng = np.random.default_rng(cfg.seed)
    ckpt_path = out / "checkpoint.pt"
    if resume:
        if not ckpt_path.exists():
            raise FileNotFoundError(f"--resume: no checkpoint at {ckpt_path}")
        ck = torch.load(ckpt_path, weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        history, start_epoch, best = ck["history"], ck["epoch"] + 1, ck["best"]
        rng.bit_generator.state = ck["rng"]
        torch.set_rng_state(ck["torch_rng"])
        log(f"resumed from epoch {ck['epoch'] + 1}, best val {cfg.select} {best:.4f}")

    if cfg.init and not resume:
        init_model, _ = load_checkpoint(cfg.init)
        # the input normalisation may change when fine-tuning; the architecture may not
        if replace(init_model.config, norm=cfg.model.norm) != cfg.model:
            raise ValueError(f"--init {cfg.init} is a {init_model.config}, not a {cfg.model}")
        model.load_state_dict(init_model.state_dict())
        log(f"initialised from {cfg.init}")
    log(f"model: {cfg.model} ({count_parameters(model) / 1e6:.2f} M parameters)")
    data = load_crdld(cfg.data, cfg.model.input_size, progress=lambda x, **k: tqdm(x, **k, leave=False),
                      hires=cfg.camera_hires)
    log(f"training images: {len(data.images)} from {cfg.data}")
    val = Validator(cfg.val, cfg.model.input_size, norm=cfg.model.norm)
    log(f"validation images: {len(val.cache.images)} from {cfg.val}")
    steps = math.ceil(len(data.images) * (1 + cfg.negatives) / cfg.batch_size)
    total_steps, done_steps = cfg.epochs * steps, start_epoch * steps
    t_start = time.monotonic() - (history[-1]["elapsed_s"] if history else 0.0)

    def progress(s: int) -> float:
        """Share of the run done: steps, or with a wall-time budget the larger of steps and time."""
        frac = min(s + done_steps, total_steps) / total_steps
        if cfg.max_minutes > 0:
            frac = max(frac, min(1.0, (time.monotonic() - t_start) / (cfg.max_minutes * 60)))
        return frac

    # cosine decay over the run; with --max-minutes it follows the clock too, so a run stopped
    # by its budget still ends at a small learning rate
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: 0.5 * (1 + math.cos(math.pi * progress(s))))
    for epoch in range(start_epoch, cfg.epochs):
        model.train()
        losses = []
        negatives = negative_images(data, round(cfg.negatives * len(data.images)), rng, cfg.negative_blur)
        bar = tqdm(list(batches(len(data.images) + len(negatives), cfg.batch_size, rng)),
                   desc=f"epoch {epoch + 1}/{cfg.epochs}")
        for idx in bar:
            x, y = _batch(data, idx, rng, cfg, cfg.model.output_size, negatives)
            loss = loss_fn(model(x), y, cfg)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            losses.append(loss.item())
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.4f}")
        probs = val.probabilities(model)
        scores = val.score(probs)
        elapsed = time.monotonic() - t_start
        rec = {"epoch": epoch + 1, "loss": float(np.mean(losses)), "elapsed_s": elapsed,
               "lr": sched.get_last_lr()[0], **{f"val_{k}": v for k, v in scores.items()}}
        history.append(rec)
        is_best = scores[cfg.select] > best
        if is_best:
            best = scores[cfg.select]
            torch.save({"model": model.state_dict(), "config": cfg.model.to_dict(), "epoch": epoch + 1,
                        "val": scores}, out / "model.pt")
        if cfg.keep_epochs:
            torch.save({"model": model.state_dict(), "config": cfg.model.to_dict(), "epoch": epoch + 1,
                        "val": scores}, out / f"epoch_{epoch + 1}.pt")
        log(f"epoch {epoch + 1}: loss {rec['loss']:.4f} val eps_paper {scores['eps_paper']:.4f} "
            f"eps_fixed {scores['eps_fixed']:.4f} theta_med {scores['theta_median']:.2f} deg "
            f"offset_med {scores['offset_median']:.1f} px failures {scores['failures']:.3f}"
            f"{' (best)' if is_best else ''} [{elapsed / 60:.1f} min]")
        torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "epoch": epoch,
                    "history": history, "best": best, "rng": rng.bit_generator.state,
                    "torch_rng": torch.get_rng_state(), "config": asdict(cfg)}, ckpt_path)
        (out / "history.json").write_text(json.dumps(history, indent=1))
        epoch_s = elapsed - (history[-2]["elapsed_s"] if len(history) > 1 else 0.0)
        if cfg.max_minutes > 0 and elapsed + 0.5 * epoch_s >= cfg.max_minutes * 60:
            log(f"time budget of {cfg.max_minutes} min reached after epoch {epoch + 1}")
            break
    best_rec = max(history, key=lambda r: r[f"val_{cfg.select}"])
    summary = {"command": " ".join(["croprow", *sys.argv[1:]]) if sys.argv[0].endswith(("croprow", "cli.py"))
               else " ".join(sys.argv), "config": asdict(cfg), "n_train": len(data.images),
               "n_val": len(val.cache.images), "parameters": count_parameters(model),
               "epochs_run": len(history), "best_epoch": best_rec["epoch"],
               "training_minutes": history[-1]["elapsed_s"] / 60, "best_val": best_rec}
    (out / "training.json").write_text(json.dumps(summary, indent=1))
    return {"history": history, "best": best, "select": cfg.select}
