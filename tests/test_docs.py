"""The documentation site: tutorials run, every registered id gets a page, the generated pages are complete.

The full ``sphinx-build -W`` takes over a minute on 2 cores (autodoc imports every module, the env frames are
rendered), so it runs in ``.ci/run`` rather than here; these tests cover what the build is made of.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
TUTORIALS = DOCS / "tutorials"
sys.path.insert(0, str(DOCS))

import generate  # noqa: E402  (docs/generate.py)

import dp_gym  # noqa: E402
from dp_gym.envs.observation import FIELDS  # noqa: E402

# tutorial script -> (tiny-budget arguments, a line its output must contain)
TUTORIAL_RUNS: dict[str, tuple[list[str], str]] = {
    "evaluate_reference.py": (["--steps", "200", "--seeds", "2"], "pos_rms"),
    "own_controller.py": (["--seeds", "2", "--scenarios", "calm_station_keeping"], "pd on calm_station_keeping"),
    "add_scenario.py": (["--seeds", "2", "--duration", "100"], "current_outage"),
    "train_ppo.py": (["--steps", "4096", "--seeds", "2", "--eval-freq", "0"], "calm_station_keeping"),
}


def test_every_tutorial_script_is_run_and_shown() -> None:
    scripts = sorted(p.name for p in TUTORIALS.glob("*.py"))
    assert scripts == sorted(TUTORIAL_RUNS), "a tutorial script without a test run (or a run without a script)"
    pages = {p.name: p.read_text() for p in TUTORIALS.glob("*.md")}
    index = pages.pop("index.md")
    for script in scripts:
        shown = [name for name, text in pages.items() if re.search(rf"literalinclude\}}\s+{re.escape(script)}", text)]
        assert shown, f"{script} is not literalinclude'd by any tutorial page"
        assert Path(shown[0]).stem in index, f"{shown[0]} is not in the tutorials toctree"


@pytest.mark.parametrize("script", sorted(TUTORIAL_RUNS))
def test_tutorial_runs(script: str, tmp_path: Path) -> None:
    args, expect = TUTORIAL_RUNS[script]
    if "--out" not in args and script != "evaluate_reference.py":
        args = [*args, "--out", str(tmp_path)]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(TUTORIALS / script), *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    assert expect in proc.stdout


def test_every_registered_id_has_a_complete_page(tmp_path: Path) -> None:
    pages = generate.write_env_pages(tmp_path, frames=False)
    ids = {i for i in gym.registry if i.startswith("dp_gym/")}
    assert set(dp_gym.ENV_IDS) <= ids
    assert {p.stem for p in pages} == {i.split("/", 1)[1] for i in ids}
    for env_id in ids:
        text = (tmp_path / "envs" / f"{generate.slug(env_id)}.rst").read_text()
        assert f"``{env_id}``" in text
        for title in ("Configuration", "Observation", "Action", "Reward", "Termination", "Version history"):
            assert f"\n{title}\n{'-' * len(title)}\n" in text, f"{env_id}: no {title} section"
        for f in FIELDS:
            assert f"``{f.name}``" in text, f"{env_id}: observation field {f.name} missing"
        spec = gym.spec(env_id)
        assert f"{spec.max_episode_steps} steps" in text
        for name in spec.kwargs:
            assert f"``{name}``" in text, f"{env_id}: registered kwarg {name} missing"
    # the environments index lists the generated pages
    assert "_generated/envs/*" in (DOCS / "envs.md").read_text()


def test_env_card_has_the_sections_the_pages_show() -> None:
    from dp_gym.envs.dp_env import DPEnv

    intro, sections = generate.card_sections(DPEnv.__doc__)
    assert intro
    for key in ("dynamics", "observation", "action", "reward", "termination", "versions"):
        assert sections.get(key), f"the env card (DPEnv docstring) has no **{key.capitalize()}** paragraph"
    assert "v0" in sections["versions"]


def test_card_sections_parser() -> None:
    doc = """Title line.

    **Reward** (weights) ``r = a + b``
    continued.

    A second paragraph of the reward.

    **Termination**: drift-off.
    """
    intro, sections = generate.card_sections(doc)
    assert intro == "Title line."
    assert sections["reward"] == "(weights) ``r = a + b``\ncontinued.\n\nA second paragraph of the reward."
    assert sections["termination"] == "drift-off."


def test_id_descriptions_come_from_the_registration_comments() -> None:
    descriptions = generate.id_comments()
    assert "box" in descriptions["dp_gym/SupplyStationKeeping-v0"]
    assert "fail" in descriptions["dp_gym/SupplyThrusterFailure-v0"]


def test_api_pages_cover_every_module(tmp_path: Path) -> None:
    on_disk = set()
    for pkg in generate.API_PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            on_disk.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    pages = generate.write_api_pages(tmp_path)
    assert {p.stem for p in pages} == on_disk
    for required in ("dp_gym", "dp_gym.envs", "dp_gym.benchmark", "baselines"):
        assert f".. automodule:: {required}\n" in (tmp_path / "api" / f"{required}.rst").read_text()


def test_verbatim_docstring_entries_name_documented_objects() -> None:
    import importlib

    conf = importlib.import_module("conf")
    modules = generate.api_modules()

    def resolves(entry: str) -> bool:
        """``entry`` is ``<module suffix>.<attribute path>`` (either part may be empty) of a documented object."""
        parts = entry.split(".")
        for mod in modules:
            for k in range(len(parts) + 1):
                head, tail = ".".join(parts[:k]), parts[k:]
                if head and mod != head and not mod.endswith("." + head):
                    continue
                obj = importlib.import_module(mod)
                try:
                    for attr in tail:
                        obj = getattr(obj, attr)
                except AttributeError:
                    continue
                return True
        return False

    stale = [e for e in conf.VERBATIM_DOCSTRINGS if not resolves(e)]
    assert not stale, f"VERBATIM_DOCSTRINGS entries that name no object (delete them): {stale}"


def test_every_config_field_is_described_on_the_config_page(tmp_path: Path) -> None:
    import dataclasses

    from dp_gym.envs import DPEnvConfig

    rows = {c["name"]: c for c in generate.config_fields()}
    assert list(rows) == [f.name for f in dataclasses.fields(DPEnvConfig)]
    undocumented = [n for n, c in rows.items() if not c["description"]]
    assert not undocumented, f"DPEnvConfig fields missing from its docstring: {undocumented}"
    assert "half-width [m]" in rows["setpoint_range"]["description"]
    assert rows["heading_scale"]["group"] == "Reward and termination"
    generate.write_env_pages(tmp_path, frames=False)
    page = (tmp_path / "config.rst").read_text()
    for name in rows:
        assert f"``{name}``" in page


def test_front_page_links_resolve_from_the_repository_root() -> None:
    """The README is the front page: its relative links and images must exist from the root."""
    text = (ROOT / "README.md").read_text()
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    assert len(targets) > 10
    missing = [t for t in targets if "://" not in t and not (ROOT / t.split("#")[0]).exists()]
    assert not missing, f"README front page links to missing files: {missing}"
    assert "python -m pip install torch==2.13.0 && python -m pip install -e \".[all]\"" in text
    assert "python -m pytest -n 2 -q" in text and "dp-gym bench" in text
    for env_id in dp_gym.ENV_IDS:
        assert f"`{env_id}`" in text, f"{env_id} missing from the front page's table of ids"
