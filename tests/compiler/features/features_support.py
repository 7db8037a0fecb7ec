"""Shared helpers of the feature tests: model files, the final value of an array variable."""

from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
MODELS = HERE / "models"
ERRORS = HERE / "errors"


def at_end(result, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """The final value of array variable `name` of size `shape` (1-based element names)."""
    out = np.empty(shape)
    for index in np.ndindex(*shape):
        out[index] = result[f"{name}[{','.join(str(i + 1) for i in index)}]"][-1]
    return out


def simulate(package: str, model: str):
    """Simulate `package.model` of models/`package`.mph with its experiment; it must succeed."""
    import mphlang

    result = mphlang.load(MODELS / f"{package}.mph", f"{package}.{model}").simulate()
    assert result.status == "success", result.message
    return result


def refused(path: Path, text: str, line: int, code: str, fragment: str) -> str:
    """Write `text` to `path`, check it, and assert the CompileError `code` at `line` says `fragment`."""
    import pytest

    import mphlang
    from mphlang.lang.diagnostics import CompileError

    path.write_text(text)
    with pytest.raises(CompileError) as caught:
        mphlang.load(path).check()
    message = str(caught.value)
    assert f"{path}:{line}:" in message and f"error[{code}]" in message and fragment in message, message
    return message
