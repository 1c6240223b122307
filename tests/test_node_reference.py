"""docs/nodes.md is what tools/gen_node_reference.py makes from the nodes' PARAMETERS and ENDPOINTS tables."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _generator():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("gen_node_reference", ROOT / "tools" / "gen_node_reference.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_node_reference_is_up_to_date() -> None:
    gen = _generator()
    assert (ROOT / "docs" / "nodes.md").read_text() == gen.render(), "docs/nodes.md is out of date: run python tools/gen_node_reference.py"


def test_every_parameter_and_endpoint_of_every_node_is_on_the_page() -> None:
    gen = _generator()
    text = (ROOT / "docs" / "nodes.md").read_text()
    for _, _, module_name in gen.NODES:
        module = importlib.import_module(module_name)
        for name, _, spec in module.PARAMETERS:
            assert f"| `{name}` |" in text and spec.description, (module_name, name)
        for endpoint in module.ENDPOINTS:
            assert f"| `{endpoint.name}` | {endpoint.kind} | `{endpoint.type}` |" in text, (module_name, endpoint)


def test_the_check_mode_fails_on_a_stale_page(tmp_path: Path) -> None:
    gen = _generator()
    stale = tmp_path / "nodes.md"
    stale.write_text(gen.render().replace("| `baud` |", "| `baudrate` |"))
    assert gen.main(["--check", "--output", str(stale)]) == 1
    assert gen.main(["--output", str(stale)]) == 0 and gen.main(["--check", "--output", str(stale)]) == 0
