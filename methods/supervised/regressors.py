"""The imitation method's regressors: scikit-learn estimators with standardized inputs and
outputs, and a torch MLP with the scikit-learn API (imported when a fit needs them)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.compose import TransformedTargetRegressor
from sklearn.ensemble import RandomForestRegressor
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from methods.imitation import MODELS


class TorchMLPRegressor(RegressorMixin, BaseEstimator):
    """Two hidden tanh layers trained full-batch with Adam on the squared error."""

    def __init__(self, hidden: int = 64, epochs: int = 200, lr: float = 1e-3,
                 seed: int = 0) -> None:
        self.hidden, self.epochs, self.lr, self.seed = hidden, epochs, lr, seed

    def fit(self, X, y):
        torch.manual_seed(self.seed)
        x = torch.as_tensor(np.asarray(X), dtype=torch.float32)
        t = torch.as_tensor(np.asarray(y).reshape(len(x), -1), dtype=torch.float32)
        self.net_ = torch.nn.Sequential(
            torch.nn.Linear(x.shape[1], self.hidden), torch.nn.Tanh(),
            torch.nn.Linear(self.hidden, self.hidden), torch.nn.Tanh(),
            torch.nn.Linear(self.hidden, t.shape[1]))
        optim = torch.optim.Adam(self.net_.parameters(), lr=self.lr)
        for _ in range(self.epochs):
            optim.zero_grad()
            loss = torch.mean((self.net_(x) - t) ** 2)
            loss.backward()
            optim.step()
        self.n_outputs_ = t.shape[1]
        return self

    def predict(self, X):
        with torch.no_grad():
            out = self.net_(torch.as_tensor(np.asarray(X), dtype=torch.float32)).numpy()
        return out.astype(np.float64) if self.n_outputs_ > 1 else out[:, 0].astype(np.float64)


def regressor(model: str, params: dict[str, Any], n: int, seed: int):
    """The standardized estimator ``model`` with its declared hyperparameters."""
    if model == "knn":
        core = KNeighborsRegressor(n_neighbors=min(params["neighbours"], n))
    elif model == "forest":
        core = RandomForestRegressor(n_estimators=params["trees"], random_state=seed, n_jobs=1)
    elif model == "mlp":
        core = TorchMLPRegressor(params["hidden"], params["epochs"], params["lr"], seed)
    else:
        raise ValueError(f"model: {model!r} is not one of {MODELS}")
    return make_pipeline(StandardScaler(), TransformedTargetRegressor(
        regressor=core, transformer=StandardScaler()))
