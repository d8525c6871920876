"""The ``neural`` front-end's networks as Ray actors: one per network, shared by every run task.

A network is built once, in its own actor (on a GPU where the cluster has one: the actors of
a spec share it, ``num_gpus = 1 / networks``), and the run tasks on any node call it through a
proxy with the network's own method (``detect`` / ``predict``), so
:class:`motslam.frontends.NeuralFrontend` takes the proxies as it takes local networks. A
CPU actor reserves no CPU: its caller waits in ``ray.get`` while it computes, and a reserved
CPU per actor could starve a small machine of task slots.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from motslam.suite.spec import NetworkSpec

#: The method each network is called by (:class:`motslam.frontends.NeuralFrontend`).
METHODS = {"maskrcnn": "detect", "dd3d": "detect", "bts": "predict"}


def build_network(name: str, net: NetworkSpec, device: str) -> Any:
    """Network ``name`` of ``net`` on ``device``: its checkpoint, or random weights drawn
    from ``net.seed`` (tests and benchmarks, as the networks' own tests build them)."""
    import torch

    from motslam.frontends.neural import WEIGHT_FILES

    options = dict(net.options.get(name, {}))
    if net.random_init:
        torch.manual_seed(net.seed)
        weights = None
        options["random_init"] = True
    else:
        assert net.weights is not None
        weights = f"{net.weights}/{WEIGHT_FILES[name]}"
    if name == "maskrcnn":
        from motslam.nets.maskrcnn import MaskRCNN

        return MaskRCNN(weights, device=device, **options)
    if name == "dd3d":
        from motslam.nets.dd3d import DD3D

        return DD3D(weights, device=device, **options)
    from motslam.nets.bts import BTS

    if net.random_init:
        options.setdefault("seed", net.seed)
    return BTS(weights, device=device, **options)


class NetworkServer:
    """One network in a process of its own (the body of a Ray actor)."""

    def __init__(self, name: str, net: NetworkSpec, device: str) -> None:
        # torchvision first: its ops library crashes when loaded after an EGL context
        # (docs/design.md section 8), and this process may have rendered before.
        import torch
        import torchvision  # noqa: F401

        torch.set_num_threads(1)
        self.name = name
        self.model = build_network(name, net, device)

    def detect(self, image: npt.NDArray[np.uint8], K: Any = None) -> Any:
        """The network's detections of ``image`` (DD3D also takes the intrinsics ``K``)."""
        return self.model.detect(image) if K is None else self.model.detect(image, K)

    def predict(self, image: npt.NDArray[np.uint8], focal: float) -> npt.NDArray[np.float32]:
        """The depth network's depth map of ``image``."""
        return np.asarray(self.model.predict(image, focal))


class RemoteNetwork:
    """A network actor seen as a local network: ``detect`` and ``predict`` wait for it."""

    def __init__(self, handle: Any) -> None:
        self.handle = handle

    def detect(self, image: npt.NDArray[np.uint8], K: Any = None) -> Any:
        """``detect`` on the actor."""
        import ray

        return ray.get(self.handle.detect.remote(image, K))

    def predict(self, image: npt.NDArray[np.uint8], focal: float) -> npt.NDArray[np.float32]:
        """``predict`` on the actor."""
        import ray

        return np.asarray(ray.get(self.handle.predict.remote(image, focal)))


def remote_networks(actors: dict[str, Any] | None) -> dict[str, RemoteNetwork]:
    """The :class:`~motslam.frontends.NeuralFrontend` keyword arguments of the actors."""
    if not actors:
        raise ValueError("networks: the neural front-end runs only with its network actors")
    return {name: RemoteNetwork(handle) for name, handle in actors.items()}


def start_actors(net: NetworkSpec) -> dict[str, Any]:
    """One actor per network of ``net`` on the connected Ray cluster."""
    import ray

    gpus = float(ray.cluster_resources().get("GPU", 0.0))
    device = net.device
    if device == "auto":
        device = "cuda" if gpus > 0 else "cpu"
    share = 1.0 / len(net.networks) if device.startswith("cuda") else 0.0
    server = ray.remote(NetworkServer)
    actors = {}
    for name in net.networks:
        actors[name] = server.options(
            num_cpus=0,
            num_gpus=share,
            max_restarts=1,
            # a runtime environment of its own gives the actor a fresh worker process
            runtime_env={"env_vars": {"MOTSLAM_SUITE_NETWORK": name}},
        ).remote(name, net, device)
    return actors


def stop_actors(actors: dict[str, Any]) -> None:
    """End the actors."""
    import ray

    for handle in actors.values():
        ray.kill(handle)
