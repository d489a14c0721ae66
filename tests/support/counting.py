"""A probe for tests: the calls a module makes to a function it imported, counted."""

from __future__ import annotations

from types import ModuleType
from typing import Any

import pytest


def count_calls(monkeypatch: pytest.MonkeyPatch, module: ModuleType, name: str) -> list[int]:
    """Count the calls ``module`` makes to its ``name`` from now on (the list's one item); the
    calls still run the real function."""
    count = [0]
    real = getattr(module, name)

    def counted(*args: Any, **kwargs: Any) -> Any:
        count[0] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return count
