"""The MLP drop detector (paper Sec. III-C): is the body dropping at this frame?

Training uses PyTorch (imported inside ``fit`` only) with the paper's weighted binary
cross-entropy (eq. 7), ``w+`` and ``w-`` from the class frequencies
(``w± = N / (2 N±)``, so both classes weigh the same in total), Adam (lr 1e-3), batch 32,
20 epochs (Sec. IV-A). Inference is plain numpy, so the online loop and ``emfall detect``
never import torch. Weights are saved as safetensors (tensors plus a JSON header, nothing
executable); inputs are standardised with the training set's mean and scale, stored alongside.

Input normalisation (``normalise="standing"``): the height columns (``h_avg``, ``Δh``, ``Δz``,
``ℓ_z``; ``HEIGHT_COLUMNS``) are divided by the track's own standing height (``features.
standing_series``: 90th percentile of ``h_avg`` over the last ``standing_window_s`` of frames
with points, at least ``standing_min_m``) before the model sees them, so a person reads about
1 upright and about 0.15-0.3 on the floor whatever the radar's height bias, mount and tilt
(real 3D People Tracking clouds read an upright person 1.3-1.7 m, the simulator about 1 m).
``w_xy`` (a body width) and ``n_pt`` (already a rate) stay as they are. The normalisation and
its two parameters are stored in the file, so the online detector applies what the model was
trained with. ``normalise="none"``: raw rows (models trained before the normalisation).

Determinism: the seed fixes the initial weights and the batch order; training runs on one
thread with deterministic kernels, so the same data and seed give byte-identical files.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.errors import FileFormatError

__all__ = [
    "HEIGHT_COLUMNS",
    "NORMALISATIONS",
    "DropMLP",
    "class_weights",
    "load_models",
    "save_models",
]

F64 = NDArray[np.float64]
#: Columns of a full feature row that are heights (m): divided by the standing height.
HEIGHT_COLUMNS: tuple[int, ...] = (0, 1, 2, 5)
#: Input normalisations a model can be trained with.
NORMALISATIONS: tuple[str, ...] = ("none", "standing")
ProgressFn = Callable[[Iterable[int], int], Iterable[int]]


def class_weights(y: NDArray[np.bool_]) -> tuple[float, float]:
    """``(w+, w-)`` of eq. 7 from class frequencies: ``N / (2 N+)`` and ``N / (2 N-)``.

    Raises
    ------
    ValueError
        When a class is absent (the weights would be infinite).
    """
    n = int(y.shape[0])
    n_pos = int(np.count_nonzero(y))
    n_neg = n - n_pos
    if n_pos == 0 or n_neg == 0:
        raise ValueError(
            f"training labels need both classes; got {n_pos} positive and {n_neg} negative"
        )
    return n / (2.0 * n_pos), n / (2.0 * n_neg)


class DropMLP:
    """A ``depth``-layer perceptron giving P(drop) for one feature row.

    Parameters
    ----------
    depth
        Number of linear layers, 2-4 (ReLU between them; paper Table V: 3 is best).
    hidden
        Width of the hidden layers.
    learning_rate, batch_size, epochs
        Adam step size, mini-batch size, passes over the data (paper: 1e-3, 32, 20).
    seed
        Seed of the initialisation and the batch order.
    columns
        Which columns of a full feature row (``features.FEATURE_NAMES``) the model reads.
    normalise
        ``"standing"``: height columns divided by the track's standing height (module
        docstring); ``"none"``: raw rows.
    standing_window_s, standing_min_m
        Window and floor of that standing height (``features.standing_series``).

    Attributes (after ``fit`` or ``load``)
    ----------
    layers_
        ``[(W, b), ...]`` float32, ``W`` of shape ``(out, in)``.
    mean_, scale_
        ``(len(columns),)`` input standardisation.
    class_weights_
        ``(w+, w-)`` used for the loss.
    history_
        Per epoch: mean training loss (and validation loss when given).
    """

    def __init__(
        self,
        *,
        depth: int = 3,
        hidden: int = 32,
        learning_rate: float = 1e-3,
        batch_size: int = 32,
        epochs: int = 20,
        seed: int = 0,
        columns: tuple[int, ...] = (0, 1, 2, 3, 4, 5),
        normalise: str = "none",
        standing_window_s: float = 10.0,
        standing_min_m: float = 1.0,
    ) -> None:
        self.depth = depth
        self.hidden = hidden
        self.learning_rate = learning_rate
        self.batch_size = batch_size
        self.epochs = epochs
        self.seed = seed
        self.columns = tuple(columns)
        self.normalise = normalise
        self.standing_window_s = float(standing_window_s)
        self.standing_min_m = float(standing_min_m)
        self.layers_: list[tuple[NDArray[np.float32], NDArray[np.float32]]] = []
        self.mean_ = np.zeros(len(self.columns))
        self.scale_ = np.ones(len(self.columns))
        self.class_weights_ = (1.0, 1.0)
        self.history_: list[dict[str, float]] = []
        self._fast: list[tuple[F64, F64]] = []
        self._cols = np.asarray(self.columns, dtype=np.intp)
        self._all_columns = self.columns == tuple(range(6))
        self._height_mask = np.zeros(6)
        self._height_mask[list(HEIGHT_COLUMNS)] = 1.0

    @property
    def normalised(self) -> bool:
        """Whether the model reads standing-height-normalised rows."""
        return self.normalise == "standing"

    def inputs(self, X: F64, standing_m: F64 | float | None = None) -> F64:
        """Full feature rows ``X`` ``(N, 6)`` as the model reads them: the height columns
        divided by ``standing_m`` (``(N,)`` or a scalar) when the model is normalised."""
        Xa = np.array(X, dtype=np.float64)
        if not self.normalised:
            return Xa
        if standing_m is None:
            raise ValueError("this DropMLP reads standing-normalised rows: give standing_m")
        s = np.asarray(standing_m, dtype=np.float64)
        if np.any(~(s > 0.0)):
            raise ValueError("standing_m must be > 0")
        inv = 1.0 / s
        mask = self._height_mask
        mult = 1.0 + mask * (float(inv) - 1.0) if s.ndim == 0 else 1.0 + mask * (inv[:, None] - 1.0)
        out: F64 = Xa * mult
        return out

    # ------------------------------------------------------------------ training

    def _check_params(self) -> None:
        if self.normalise not in NORMALISATIONS:
            raise ValueError(
                f"The 'normalise' parameter must be one of {NORMALISATIONS}. "
                f"Got {self.normalise!r} instead."
            )
        if self.depth not in (2, 3, 4):
            raise ValueError(f"The 'depth' parameter must be 2, 3 or 4. Got {self.depth} instead.")
        for name in ("hidden", "batch_size", "epochs"):
            if getattr(self, name) < 1:
                raise ValueError(
                    f"The '{name}' parameter must be >= 1. Got {getattr(self, name)} instead."
                )
        if not self.learning_rate > 0:
            raise ValueError(
                f"The 'learning_rate' parameter must be > 0. Got {self.learning_rate} instead."
            )

    def fit(
        self,
        X: F64,
        y: NDArray[np.bool_],
        *,
        X_val: F64 | None = None,
        y_val: NDArray[np.bool_] | None = None,
        standing_m: F64 | None = None,
        standing_val_m: F64 | None = None,
        progress: ProgressFn | None = None,
    ) -> DropMLP:
        """Train on full feature rows ``X`` ``(N, 6)`` with drop labels ``y`` ``(N,)``
        (``standing_m`` ``(N,)``: each row's standing height, needed when normalised)."""
        self._check_params()
        X = self.inputs(X, standing_m)
        if X_val is not None:
            X_val = self.inputs(X_val, standing_val_m)
        y = np.asarray(y, dtype=bool)
        if X.ndim != 2 or X.shape[0] != y.shape[0]:
            raise ValueError(f"X must be (N, F) with N = len(y) = {y.shape[0]}; got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ValueError("X holds NaN or infinite values")
        import torch

        Xc = X[:, self.columns]
        self.mean_ = Xc.mean(axis=0)
        scale = Xc.std(axis=0)
        self.scale_ = np.where(scale > 1e-9, scale, 1.0)
        w_pos, w_neg = class_weights(y)
        self.class_weights_ = (w_pos, w_neg)

        threads = torch.get_num_threads()
        deterministic = torch.are_deterministic_algorithms_enabled()
        torch.set_num_threads(1)
        torch.use_deterministic_algorithms(True)
        try:
            gen = torch.Generator().manual_seed(self.seed)
            torch.manual_seed(self.seed)
            dims = [len(self.columns)] + [self.hidden] * (self.depth - 1) + [1]
            mods: list[torch.nn.Module] = []
            for i in range(self.depth):
                mods.append(torch.nn.Linear(dims[i], dims[i + 1]))
                if i < self.depth - 1:
                    mods.append(torch.nn.ReLU())
            net = torch.nn.Sequential(*mods)
            opt = torch.optim.Adam(net.parameters(), lr=self.learning_rate)
            xt = torch.from_numpy(((Xc - self.mean_) / self.scale_).astype(np.float32))
            yt = torch.from_numpy(y.astype(np.float32))
            wt = torch.where(yt > 0.5, torch.tensor(w_pos), torch.tensor(w_neg)).float()
            xv = yv = wv = None
            if X_val is not None and y_val is not None and len(y_val):
                xv = torch.from_numpy(
                    ((np.asarray(X_val)[:, self.columns] - self.mean_) / self.scale_).astype(
                        np.float32
                    )
                )
                yv = torch.from_numpy(np.asarray(y_val, dtype=np.float32))
                wv = torch.where(yv > 0.5, torch.tensor(w_pos), torch.tensor(w_neg)).float()
            loss_fn = torch.nn.BCEWithLogitsLoss(reduction="none")
            self.history_ = []
            n = xt.shape[0]
            epochs: Iterable[int] = range(self.epochs)
            if progress is not None:
                epochs = progress(epochs, self.epochs)
            for epoch in epochs:
                net.train()
                order = torch.randperm(n, generator=gen)
                total = 0.0
                for s in range(0, n, self.batch_size):
                    b = order[s : s + self.batch_size]
                    opt.zero_grad()
                    # eq. 7: -(1/N) Σ w+ y log ŷ + w- (1 - y) log(1 - ŷ)
                    loss = (loss_fn(net(xt[b]).squeeze(1), yt[b]) * wt[b]).mean()
                    loss.backward()
                    opt.step()
                    total += float(loss.detach()) * int(b.shape[0])
                rec = {"epoch": float(epoch + 1), "train_loss": total / n}
                if xv is not None and yv is not None and wv is not None:
                    net.eval()
                    with torch.no_grad():
                        vl = (loss_fn(net(xv).squeeze(1), yv) * wv).mean()
                    rec["val_loss"] = float(vl)
                self.history_.append(rec)
            linears = [m for m in net if isinstance(m, torch.nn.Linear)]
            self.layers_ = [
                (
                    m.weight.detach().numpy().astype(np.float32).copy(),
                    m.bias.detach().numpy().astype(np.float32).copy(),
                )
                for m in linears
            ]
        finally:
            torch.set_num_threads(threads)
            torch.use_deterministic_algorithms(deterministic)
        self._prepare()
        return self

    # ------------------------------------------------------------------ inference

    def _prepare(self) -> None:
        # Fold the standardisation into the first layer; float64 for a stable numpy path.
        fast: list[tuple[F64, F64]] = []
        for i, (W, b) in enumerate(self.layers_):
            W64, b64 = W.astype(np.float64), b.astype(np.float64)
            if i == 0:
                W64 = W64 / self.scale_[None, :]
                b64 = b64 - W64 @ self.mean_
            fast.append((np.ascontiguousarray(W64.T), b64))
        self._fast = fast
        self._cols = np.asarray(self.columns, dtype=np.intp)
        self._all_columns = self.columns == tuple(range(6))

    def decision_function(self, X: F64, standing_m: F64 | float | None = None) -> F64:
        """Logits for full feature rows ``X`` ``(N, 6)`` (or one row ``(6,)``)."""
        if not self._fast:
            raise ValueError("this DropMLP is not fitted; call fit or load first")
        Xa = self.inputs(X, standing_m)
        h = Xa[..., list(self.columns)]
        last = len(self._fast) - 1
        for i, (Wt, b) in enumerate(self._fast):
            h = h @ Wt + b
            if i < last:
                np.maximum(h, 0.0, out=h)
        out: F64 = h[..., 0]
        return out

    def predict_proba(self, X: F64, standing_m: F64 | float | None = None) -> F64:
        """P(drop) for feature rows ``X`` ``(N, 6)`` → ``(N,)`` (a 0-d array for one row);
        ``standing_m`` (``(N,)`` or a scalar) for a normalised model."""
        z = np.clip(self.decision_function(X, standing_m), -60.0, 60.0)
        out: F64 = 1.0 / (1.0 + np.exp(-z))
        return out

    def predict_one(self, row: F64, standing_m: float = 1.0) -> float:
        """P(drop) for one ``(6,)`` row, the online loop's fast path (``standing_m``: the
        track's standing height, read by a normalised model only)."""
        if self.normalise == "standing" and standing_m != 1.0:
            row = row * (1.0 + self._height_mask * (1.0 / standing_m - 1.0))
        h = row if self._all_columns else row[self._cols]
        last = len(self._fast) - 1
        for i, (Wt, b) in enumerate(self._fast):
            h = h @ Wt
            h += b
            if i < last:
                np.maximum(h, 0.0, out=h)
        z = min(max(float(h[0]), -60.0), 60.0)
        return 1.0 / (1.0 + math.exp(-z))

    # ------------------------------------------------------------------ files

    def to_tensors(self, prefix: str) -> dict[str, NDArray[Any]]:
        """The model's arrays under ``prefix``."""
        out: dict[str, NDArray[Any]] = {
            f"{prefix}.mean": self.mean_.astype(np.float64),
            f"{prefix}.scale": self.scale_.astype(np.float64),
        }
        for i, (W, b) in enumerate(self.layers_):
            out[f"{prefix}.layer{i}.weight"] = W
            out[f"{prefix}.layer{i}.bias"] = b
        return out

    def describe(self) -> dict[str, Any]:
        """Hyper-parameters and training record (stored in the file header)."""
        return {
            "depth": self.depth,
            "hidden": self.hidden,
            "learning_rate": self.learning_rate,
            "batch_size": self.batch_size,
            "epochs": self.epochs,
            "seed": self.seed,
            "columns": list(self.columns),
            "normalise": self.normalise,
            "standing_window_s": self.standing_window_s,
            "standing_min_m": self.standing_min_m,
            "class_weights": list(self.class_weights_),
            "history": self.history_,
        }

    @classmethod
    def from_tensors(
        cls, tensors: Mapping[str, NDArray[Any]], prefix: str, info: Mapping[str, Any]
    ) -> DropMLP:
        """Rebuild a model saved by ``to_tensors`` / ``describe``."""
        model = cls(
            depth=int(info["depth"]),
            hidden=int(info["hidden"]),
            learning_rate=float(info["learning_rate"]),
            batch_size=int(info["batch_size"]),
            epochs=int(info["epochs"]),
            seed=int(info["seed"]),
            columns=tuple(int(c) for c in info["columns"]),
            normalise=str(info.get("normalise", "none")),
            standing_window_s=float(info.get("standing_window_s", 10.0)),
            standing_min_m=float(info.get("standing_min_m", 1.0)),
        )
        if model.normalise not in NORMALISATIONS:
            raise ValueError(f"normalise {model.normalise!r}")
        model.mean_ = np.asarray(tensors[f"{prefix}.mean"], dtype=np.float64)
        model.scale_ = np.asarray(tensors[f"{prefix}.scale"], dtype=np.float64)
        model.layers_ = [
            (
                np.asarray(tensors[f"{prefix}.layer{i}.weight"], dtype=np.float32),
                np.asarray(tensors[f"{prefix}.layer{i}.bias"], dtype=np.float32),
            )
            for i in range(model.depth)
        ]
        model.class_weights_ = (float(info["class_weights"][0]), float(info["class_weights"][1]))
        model.history_ = list(info.get("history", []))
        model._prepare()
        return model

    def save(self, path: str | Path, metadata: Mapping[str, Any] | None = None) -> None:
        """Write this model alone (as ``points``) to a safetensors file."""
        save_models(path, {"points": self}, metadata)

    @classmethod
    def load(cls, path: str | Path, name: str = "points") -> DropMLP:
        """Read model ``name`` from a file written by ``save`` / ``save_models``."""
        models, _meta = load_models(path)
        if name not in models:
            raise FileFormatError(f"{path} holds models {sorted(models)}; expected {name!r}")
        return models[name]


def save_models(
    path: str | Path, models: Mapping[str, DropMLP], metadata: Mapping[str, Any] | None = None
) -> None:
    """Write several named models and free-form metadata to one safetensors file.

    The header is deterministic (sorted keys), so equal models give byte-identical files.
    """
    tensors: dict[str, NDArray[Any]] = {}
    info: dict[str, Any] = {}
    for name in sorted(models):
        tensors.update(models[name].to_tensors(name))
        info[name] = models[name].describe()
    header = {
        "format": "emfall-drop-mlp/1",
        "models": json.dumps(info, sort_keys=True),
        "metadata": json.dumps(dict(metadata or {}), sort_keys=True),
    }
    try:
        Path(path).write_bytes(_safetensors_bytes(tensors, header))
    except OSError as exc:
        raise FileFormatError(f"cannot write model file {path}: {exc.strerror or exc}") from None


_DTYPES = {np.dtype("<f4"): "F32", np.dtype("<f8"): "F64"}


def _safetensors_bytes(tensors: Mapping[str, NDArray[Any]], metadata: Mapping[str, str]) -> bytes:
    """The safetensors encoding with sorted keys everywhere (the reference writer orders its
    header by a hash map, so equal content could give different bytes).

    Layout: u64 little-endian header length, the JSON header (tensor name → dtype, shape,
    byte range; ``__metadata__``), padded with spaces to 8 bytes, then the raw tensors.
    """
    header: dict[str, Any] = {"__metadata__": dict(sorted(metadata.items()))}
    blobs: list[bytes] = []
    offset = 0
    for name in sorted(tensors):
        arr = np.ascontiguousarray(tensors[name])
        arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
        data = arr.tobytes()
        header[name] = {
            "dtype": _DTYPES[arr.dtype],
            "shape": list(arr.shape),
            "data_offsets": [offset, offset + len(data)],
        }
        blobs.append(data)
        offset += len(data)
    text = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    return len(text).to_bytes(8, "little") + text + b"".join(blobs)


def load_models(path: str | Path) -> tuple[dict[str, DropMLP], dict[str, Any]]:
    """Read a file written by ``save_models``: ``({name: model}, metadata)``.

    Raises
    ------
    FileFormatError
        When the file is missing, is not safetensors, or is not an emfall model file.
    """
    from safetensors import safe_open

    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"model file {path} not found")
    try:
        with safe_open(str(path), framework="numpy") as fh:
            header = fh.metadata() or {}
            tensors = {k: fh.get_tensor(k) for k in fh.keys()}  # noqa: SIM118
    except Exception as exc:  # safetensors raises its own error types for bad files
        raise FileFormatError(f"model file {path} is not a safetensors file: {exc}") from None
    if header.get("format") != "emfall-drop-mlp/1":
        raise FileFormatError(
            f"model file {path} has format {header.get('format')!r}; expected 'emfall-drop-mlp/1'"
        )
    try:
        info = json.loads(header["models"])
        meta = json.loads(header.get("metadata", "{}"))
        models = {name: DropMLP.from_tensors(tensors, name, info[name]) for name in info}
    except (KeyError, ValueError, TypeError) as exc:
        raise FileFormatError(f"model file {path} is inconsistent: missing {exc}") from None
    return models, meta
