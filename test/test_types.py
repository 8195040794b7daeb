"""Run mypy over the package (the configuration in mypy.ini): the core is fully typed."""

from pathlib import Path

from mypy import api
import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.linter
def test_mypy(monkeypatch):
    """The package type-checks without errors."""
    monkeypatch.chdir(REPO)
    out, err, status = api.run(['--config-file', str(REPO / 'mypy.ini')])
    assert status == 0, out + err
