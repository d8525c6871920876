"""The paper's networks in PyTorch (CPU): Mask R-CNN R50-FPN, DD3D (DLA-34) and BTS.

Importing :mod:`motslam` does not import torch; these modules do. Weights are never
downloaded: each network loads a checkpoint file that the user supplies
(:func:`motslam.nets.checkpoint.load_checkpoint`), or starts from random weights only when
asked to explicitly (``random_init=True``, for tests and benchmarks).
"""
