"""The small segment networks run by OpenCV's DNN engine, which is what gives a frame room inside its
one-core budget: the trained torch network (batch norm folded, torch_infer.inference_copy) is exported
as ONNX in memory (torch's TorchScript exporter, the `onnx` package) and read by `cv2.dnn`, whose
convolutions of a few channels are faster on one core than oneDNN's. On the watertank frames
(the U-Net of width 8 on a 148 x 128 input, range_step 3, one thread): 7.4 ms frozen TorchScript against
4.8 ms here, medians of 600 runs taken in turn; outputs equal within 2e-6 (float rounding).

Nothing is stored: the weights in a model file stay the trained torch ones and the ONNX graph is made
again when a model is opened (about 70 ms; the first export of a process also imports the exporter,
about 1 s). The copy is checked against torch on an example input before it is used; where exporting,
reading or that check fails, `opencv_copy` returns None and the caller keeps the torch copy.
`SONARDESK_INFERENCE=torch` in the environment turns this off (every network runs in torch), to compare.
A cv2.dnn.Net is not safe to run from two threads at once, so each copy runs one forward at a time.
"""

from __future__ import annotations

import io
import os
import threading
import warnings
from typing import Sequence

import cv2
import numpy as np

TOLERANCE = 1e-3      # largest difference from torch's outputs on the example, relative to their scale


class OpenCVNet:
    """A cv2.dnn network with named inputs, called like the torch copy but on numpy arrays (float32)."""

    def __init__(self, net, input_names: Sequence[str], example: Sequence[np.ndarray]):
        self._net, self._lock = net, threading.Lock()
        self.used = [i for i, (n, x) in enumerate(zip(input_names, example)) if self._takes(n, x)]
        self.input_names = [input_names[i] for i in self.used]

    def _takes(self, name: str, x: np.ndarray) -> bool:
        """Whether the graph has this input: the exporter leaves out an argument the network never reads
        (the namer without patches)."""
        try:
            self._net.setInput(np.ascontiguousarray(x, dtype=np.float32), name)
            return True
        except cv2.error:
            return False

    def __call__(self, *inputs: np.ndarray) -> np.ndarray:
        with self._lock:
            for i, name in zip(self.used, self.input_names):
                self._net.setInput(np.ascontiguousarray(inputs[i], dtype=np.float32), name)
            return self._net.forward()


def opencv_copy(fast, example: Sequence[np.ndarray], dynamic: dict[int, str] | None = None) -> OpenCVNet | None:
    """fast: an evaluation copy of a torch network (batch norm folded); example: one input array per
    argument of its forward. dynamic: the axes that may change size between calls ({axis: name}), the
    same for every input and the output. None where OpenCV cannot run it as torch does."""
    if os.environ.get("SONARDESK_INFERENCE", "auto").lower() == "torch":
        return None
    try:
        import torch

        names = [f"x{i}" for i in range(len(example))]
        axes = {n: dict(dynamic or {}) for n in names + ["y"]}
        tensors = tuple(torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)) for x in example)
        buf = io.BytesIO()
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore")       # the TorchScript exporter is marked deprecated in torch 2.9+
            torch.onnx.export(fast, tensors, buf, dynamo=False, opset_version=17, input_names=names,
                              output_names=["y"], dynamic_axes=axes)
            want = fast(*tensors).numpy()
        net = OpenCVNet(cv2.dnn.readNetFromONNX(np.frombuffer(buf.getvalue(), np.uint8)), names, example)
        got = net(*example)
        scale = max(float(np.abs(want).max()), 1.0)
        if got.shape != want.shape or not float(np.abs(got - want).max()) <= TOLERANCE * scale:
            return None
        return net
    except Exception:        # no exporter, no onnx package, an operator OpenCV lacks: the torch copy
        return None
