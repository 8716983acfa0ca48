"""Offline tools: CRDLD ground truth, the epsilon metric, classes, evaluation reports,
benchmarks and synthetic row masks. Never imported by the nodes' hot path."""
