"""The Takegaki-Arimoto task-space PD baseline (a true-model oracle)."""

from rled_control.controllers.ta_pd.law import (
    TakegakiArimotoGains,
    TakegakiArimotoPD,
    TakegakiArimotoState,
)

__all__ = [
    "TakegakiArimotoGains",
    "TakegakiArimotoPD",
    "TakegakiArimotoState",
]
