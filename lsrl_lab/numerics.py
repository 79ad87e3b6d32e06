"""Which floating-point behaviour this machine has: the key under which a run is bit-reproducible.

A run is bit-identical only where the same kernels compute it: the same package versions *and* the
same CPU code paths (torch dispatches its kernels on the CPU's vector width, AVX2 or AVX-512; MKL,
oneDNN, OpenBLAS, numpy's SIMD loops and OpenCV do the same). On another CPU the first few
round-off differences grow through training: the run is a draw from the same distribution, not the
same trajectory (docs/reproducibility.md).

`kernel_key()` names that behaviour: a digest of the versions, torch's CPU capability and the exact
outputs of the operations a run is made of (linear layers and their gradients at the agents' shapes,
the Nature CNN's convolutions, C51's log-softmax, Adam, the elementwise maths, numpy's projections and
eigen-solvers, OpenCV's frame resize, a MuJoCo rollout). Two machines with the same key give the same
runs; `describe()` says in words what was measured. The pinned-run tests key their exact pins by it.
"""

from __future__ import annotations

import functools
import hashlib
import platform
from importlib import metadata

import numpy as np

__all__ = ["kernel_key", "describe", "cpu_name", "AVX2_EMULATION"]

AVX2_EMULATION = {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2", "MKL_ENABLE_INSTRUCTIONS": "AVX2",
                  "NPY_DISABLE_CPU_FEATURES": "X86_V4", "OPENBLAS_CORETYPE": "Haswell"}
"""Environment that makes an AVX-512 machine take the AVX2 code paths of torch, oneDNN, MKL, numpy and
OpenBLAS (set before the process starts). It imitates an AVX2-only CPU's kernels, not its vendor: what
MKL or OpenBLAS choose on an AMD processor can still differ (docs/reproducibility.md)."""

VERSIONED = ("torch", "numpy", "gymnasium", "ale-py", "mujoco", "opencv-python-headless")


def cpu_name() -> str:
    """The CPU's model name (Linux: /proc/cpuinfo), else what platform reports."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _versions() -> dict:
    out = {}
    for dist in VERSIONED:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def _torch_outputs(digest) -> None:
    import torch

    g = torch.Generator().manual_seed(0)
    with torch.random.fork_rng():
        torch.manual_seed(0)
        # the agents' linear layers (GYMIC MLP, Atari dueling head, SAC MLP) forward and backward
        for batch, n_in, n_out in ((32, 184, 128), (32, 3136, 512), (512, 3136, 512), (128, 17, 256), (256, 256, 256)):
            layer = torch.nn.Linear(n_in, n_out)
            x = torch.randn(batch, n_in, generator=g)
            y = torch.relu(layer(x))
            y.square().mean().backward()
            for t in (y, layer.weight.grad, layer.bias.grad):
                digest(t)
        # the Nature CNN's three convolutions, forward and backward
        x = torch.rand(32, 4, 84, 84, generator=g, requires_grad=True)
        convs = [torch.nn.Conv2d(4, 32, 8, 4), torch.nn.Conv2d(32, 64, 4, 2), torch.nn.Conv2d(64, 64, 3, 1)]
        y = x
        for conv in convs:
            y = torch.relu(conv(y))
        y.sum().backward()
        digest(y), digest(x.grad), digest(convs[0].weight.grad)
        # C51's distribution, the elementwise maths, reductions, Adam's step
        z = torch.randn(512, 51, generator=g) * 3
        for t in (torch.log_softmax(z, -1), torch.softmax(z, -1), z.exp(), z.tanh(), torch.nn.functional.softplus(z),
                  z.abs().log(), z.sum(0), z.mean(), z.norm()):
            digest(t)
        p = torch.nn.Parameter(torch.randn(4096, generator=g))
        opt = torch.optim.Adam([p], lr=6.25e-5, eps=1.5e-4)
        for _ in range(3):
            opt.zero_grad()
            (p.sin() * p).sum().backward()
            opt.step()
        digest(p.detach())
        digest(torch.randn(1000)), digest(torch.empty(1000).uniform_(-1, 1))


def _numpy_outputs(digest) -> None:
    rng = np.random.default_rng(0)
    a = rng.standard_normal((32, 28224)).astype(np.float32)  # SimHash of a flattened Atari stack
    digest(a @ rng.standard_normal(28224).astype(np.float32))
    digest(a[:, :184] @ rng.standard_normal((184, 64)).astype(np.float32))
    m = rng.standard_normal((33, 40))
    m = m @ m.T
    digest(np.linalg.eigvalsh(m)), digest(np.array(np.linalg.slogdet(m + np.eye(33))))
    v = rng.standard_normal(4099)
    digest(np.exp(v)), digest(np.log(np.abs(v))), digest(np.tanh(v)), digest(v.sum())
    f = v.astype(np.float32)
    digest(np.exp(f)), digest(np.log(np.abs(f))), digest(np.tanh(f)), digest(f.sum())


def _opencv_outputs(digest) -> None:
    try:
        import cv2
    except ImportError:
        return
    frame = np.random.default_rng(0).integers(0, 256, (210, 160), dtype=np.uint8)
    digest(cv2.resize(frame, (84, 84), interpolation=cv2.INTER_AREA))


def _mujoco_outputs(digest) -> None:
    try:
        import mujoco
    except ImportError:
        return
    xml = """<mujoco><worldbody><geom type="plane" size="5 5 .1"/>
      <body pos="0 0 1"><freejoint/><geom type="capsule" size=".05 .3" euler="0 30 10"/>
        <body pos="0 0 -.35"><joint type="hinge" axis="0 1 0"/><geom type="capsule" size=".04 .25"/></body>
      </body></worldbody></mujoco>"""  # a falling two-link body: contacts, a hinge, the integrator
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for _ in range(300):
        mujoco.mj_step(model, data)
    digest(data.qpos.copy()), digest(data.qvel.copy())


@functools.lru_cache(maxsize=None)
def _measure() -> tuple[str, dict]:
    import torch

    h = hashlib.sha256()

    def digest(array) -> None:
        if hasattr(array, "detach"):
            array = array.detach().numpy()
        h.update(np.ascontiguousarray(array).tobytes())

    info = {"cpu": cpu_name(), "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(), **_versions()}
    h.update(repr(sorted((k, v) for k, v in info.items() if k != "cpu")).encode())  # the CPU's name is not behaviour
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the runs' default; a reduction's order can depend on the thread count
    try:
        for part in (_torch_outputs, _numpy_outputs, _opencv_outputs, _mujoco_outputs):
            part(digest)
    finally:
        torch.set_num_threads(threads)
    return h.hexdigest()[:16], info


def kernel_key() -> str:
    """A 16-hex-digit name of this machine's floating-point behaviour (versions + kernels' outputs)."""
    return _measure()[0]


def describe() -> dict:
    """The key and what it was measured on: CPU model, torch's CPU capability, the package versions."""
    key, info = _measure()
    return {"key": key, **info}


if __name__ == "__main__":
    for name, value in describe().items():
        print(f"{name}: {value}")
