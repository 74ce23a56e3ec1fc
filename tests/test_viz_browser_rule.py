"""The browser tests' rule: a missing Chromium skips them, except under CI where it fails."""

from __future__ import annotations

import pytest

from tests.browser import chromium_executable, in_ci


@pytest.mark.parametrize(
    ("ci", "expected"), [("", pytest.skip.Exception), ("true", pytest.fail.Exception)]
)
def test_missing_chromium_skips_outside_ci_and_fails_under_ci(
    monkeypatch: pytest.MonkeyPatch, ci: str, expected: type[BaseException]
) -> None:
    """With no Chromium at $RLED_CHROMIUM, the helper skips (no CI) or fails (CI=true)."""
    monkeypatch.setenv("RLED_CHROMIUM", "/nonexistent/chromium")
    monkeypatch.setenv("CI", ci)
    with pytest.raises(expected, match="no Chromium at /nonexistent/chromium"):
        chromium_executable()


@pytest.mark.parametrize(
    ("value", "ci"), [("", False), ("0", False), ("false", False), ("true", True), ("1", True)]
)
def test_ci_is_any_value_but_empty_zero_or_false(
    monkeypatch: pytest.MonkeyPatch, value: str, ci: bool
) -> None:
    """$CI counts as set unless empty, 0 or false (GitHub Actions and GitLab set 'true')."""
    monkeypatch.setenv("CI", value)
    assert in_ci() is ci
