"""``dp-gym train`` refuses user mistakes by name before training (no tracebacks), and the shipped recipes are
package data in a layout both rl_zoo3 and ``dp-gym train`` read (fast: no training)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")
pytest.importorskip("yaml")

import baselines
from baselines.reference import DEFAULT_CONFIG_PATH, load_config
from baselines.rl.algos import algo_params
from baselines.rl.recipe import (
    PROJECT_BLOCK,
    PROJECT_KEYS,
    RECIPES,
    ZOO_KEYS,
    ConfigError,
    load_hyperparams,
    packaged_recipes,
    read_recipe,
    recipe_file,
)
from baselines.rl.train import main

ENV_ID = "dp_gym/SupplyStationKeeping-v0"
ZOO_ALGO = {"ppo": "ppo", "ppo_calm": "ppo", "ppo_calm_long": "ppo", "ppo_stack": "ppo", "recurrentppo": "recurrentppo",
            "sac": "sac", "td3": "td3"}


def _refused(capsys, argv: list[str], *fragments: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for f in fragments:
        assert f in err, (f, err)
    return err


@pytest.fixture
def fake_run(tmp_path) -> Path:
    """A run folder as ``dp-gym train`` leaves it (config.json + model.zip); argument checks come before loading."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"algo": "ppo", "env_id": ENV_ID, "seed": 0, "hyperparams": {}}))
    (run / "model.zip").write_bytes(b"")
    return run


#: (algo, one --params entry, what the refusal must say)
BAD_PARAMS = (
    ("ppo", "learning_rate=abc", "learning_rate must be a positive number or a schedule 'lin_<x>', got 'abc'"),
    ("ppo", "n_envs=0", "n_envs must be an integer >= 1, got 0"),
    ("ppo", "n_envs=true", "n_envs must be an integer"),
    ("ppo", "gamma=1.5", "gamma must be in (0, 1]"),
    ("ppo", "batch_size=6.5", "batch_size must be"),
    ("ppo", "normalize=maybe", "normalize must be"),
    ("ppo", "policy_kwargs=dict(net_arch=[64", "policy_kwargs"),
    ("ppo", "noise_type=normal", "noise_type"),
    ("ppo", "gamma", "--params expects KEY=VALUE"),
    ("sac", "ent_coef=automatic", "ent_coef"),
    ("sac", "train_freq=[1, 'hour']", "train_freq"),
    ("ppo", "bc_teacher=pid", "bc_teacher must be one of"),
    ("ppo", "bc_steps=0", "bc_steps must be a positive integer"),
)


def test_bad_values_named(tmp_path, capsys):
    out = tmp_path / "x"
    for algo, param, message in BAD_PARAMS:
        _refused(capsys, ["--algo", algo, "--params", param, "--run-dir", str(out)], message)
    for n in ("0", "-5", "12.5"):
        _refused(capsys, ["--algo", "ppo", "-n", n, "--run-dir", str(out)], "-n/--n-timesteps must be a positive")
    _refused(capsys, ["--algo", "ppo", "--bench", "no_such_scenario", "--run-dir", str(out)],
             "--bench: unknown scenario(s) ['no_such_scenario']")
    _refused(capsys, ["--algo", "ppo", "--device", "toaster", "--run-dir", str(out)], "--device 'toaster'")
    _refused(capsys, ["--algo", "ppo", "--torch-threads", "0", "--run-dir", str(out)], "--torch-threads must be >= 1")
    _refused(capsys, ["--algo", "ppo", "--config", str(tmp_path / "none.yml")], "no such file, nor a shipped recipe")
    _refused(capsys, ["--algo", "ppo", "--seed", "1", "--seeds", "0", "1"], "--seed and --seeds exclude each other")
    _refused(capsys, ["--algo", "ppo", "--seeds", "0", "0"], "--seeds must be distinct")
    _refused(capsys, ["--algo", "ppo", "--address", "127.0.0.1:1"], "--address and --num-cpus need --backend ray")
    _refused(capsys, [], "--algo is required")
    assert not out.exists()


def test_malformed_recipe_files(tmp_path, capsys):
    bad = tmp_path / "bad.yml"
    bad.write_text("default: [unclosed\n")
    _refused(capsys, ["--algo", "ppo", "--config", str(bad)], "malformed YAML")
    bad.write_text("- just\n- a list\n")
    _refused(capsys, ["--algo", "ppo", "--config", str(bad)], "top level must be a mapping")
    bad.write_text("default:\n  n_envs: 2\n  observation: observer\n")
    _refused(capsys, ["--algo", "ppo", "--config", str(bad)], "['observation'] belong in the 'dp_gym:' block")
    bad.write_text("default:\n  n_envs: 2\ndp_gym:\n  default: {n_steps: 64}\n")
    _refused(capsys, ["--algo", "ppo", "--config", str(bad)], "['n_steps'] in the 'dp_gym:' block are not project keys")
    bad.write_text("default:\n  frame_stack: 4\n")
    _refused(capsys, ["--algo", "ppo", "--config", str(bad)], "rl_zoo3 key(s) ['frame_stack'] are not supported")


def test_resume_refusals(tmp_path, fake_run, capsys):
    _refused(capsys, ["--resume", str(tmp_path / "nowhere")], "no such run folder")
    _refused(capsys, ["--resume", str(fake_run), "--params", "gamma=0.9"], "conflicting: --params gamma")
    _refused(capsys, ["--resume", str(fake_run), "--algo", "sac"], "--algo sac (the run has ppo)")
    _refused(capsys, ["--resume", str(fake_run), "--env", "dp_gym/TankerMooring-v0"], "--env dp_gym/TankerMooring-v0")
    _refused(capsys, ["--resume", str(fake_run), "--seed", "3"], "--seed 3 (the run has 0)")
    _refused(capsys, ["--resume", str(fake_run), "--config", "ppo_calm"], "--config")
    _refused(capsys, ["--resume", str(fake_run), "-n", "-5"], "-n/--n-timesteps must be a positive")
    (fake_run / "config.json").write_text('{"algo": "ppo", "env_id": ')  # torn write
    _refused(capsys, ["--resume", str(fake_run)], "config.json is not valid JSON")
    (fake_run / "config.json").write_text('{"algo": "ppo"}')
    _refused(capsys, ["--resume", str(fake_run)], "config.json lacks ['env_id', 'hyperparams', 'seed']")
    (fake_run / "config.json").write_text(json.dumps({"algo": "ppo", "env_id": ENV_ID, "seed": 0, "hyperparams": {}}))
    (fake_run / "model.zip").unlink()
    _refused(capsys, ["--resume", str(fake_run)], "no model.zip to continue from")
    (fake_run / "config.json").unlink()
    _refused(capsys, ["--resume", str(fake_run)], "no config.json")


def test_new_run_refuses_a_trained_folder(fake_run, capsys):
    from baselines.rl.train import train

    with pytest.raises(ConfigError, match="already holds a trained model; continue it with --resume"):
        train("ppo", ENV_ID, None, {"n_timesteps": 64}, fake_run, progress_bar=False)


def test_configs_are_package_data():
    root = Path(baselines.__file__).resolve().parent
    assert Path(str(DEFAULT_CONFIG_PATH)).resolve() == root / "configs" / "reference_paper.toml"
    assert Path(str(RECIPES)).resolve() == root / "configs" / "rl"
    load_config()  # the default reference config is read through importlib.resources
    assert {"ppo", "sac", "td3", "recurrentppo"} <= set(packaged_recipes())
    assert recipe_file("ppo", "ppo_calm") == RECIPES / "ppo_calm.yml"
    top = root.parent / "configs"
    if top.exists():  # a checkout: the top-level configs/ is the same files, not a copy
        assert top.resolve() == (root / "configs").resolve()


def test_a_shipped_recipe_name_wins_over_a_folder_of_that_name(tmp_path, monkeypatch):
    """``--config ppo_calm`` from a folder holding a run folder ``ppo_calm/`` is the shipped recipe; a folder that
    is no shipped name is refused by name."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ppo_calm").mkdir()
    (tmp_path / "my_runs").mkdir()
    assert recipe_file("ppo", "ppo_calm") == RECIPES / "ppo_calm.yml"
    with pytest.raises(ConfigError, match="my_runs: not a file"):
        recipe_file("ppo", "my_runs")


@pytest.mark.parametrize("name", sorted(ZOO_ALGO))
def test_recipe_layout_readable_by_both(name):
    """What rl_zoo3 reads (the env-id block, else ``default``, passed to the algorithm) holds only zoo keys and
    constructor arguments, as numbers where numbers are meant; dp-gym train resolves every block of the file."""
    algo = ZOO_ALGO[name]
    data = read_recipe(recipe_file(algo, name))
    allowed = set(ZOO_KEYS) | set(algo_params(algo))
    env_ids = [k for k in data if "/" in k] or [ENV_ID]
    for env_id in env_ids:
        zoo_block = data.get(env_id, data.get("default"))
        assert set(zoo_block) <= allowed, sorted(set(zoo_block) - allowed)
        assert isinstance(zoo_block["n_timesteps"], int) and isinstance(zoo_block["n_envs"], int)
        hp = load_hyperparams(algo, env_id, recipe_file(algo, name))
        for k, v in zoo_block.items():
            assert hp[k] == v, k
        project = {**data[PROJECT_BLOCK].get("default", {}), **data[PROJECT_BLOCK].get(env_id, {})}
        assert set(project) <= set(PROJECT_KEYS)
        for k, v in project.items():
            assert hp[k] == v, k


def test_dotted_override_and_alias():
    hp = load_hyperparams("ppo_lstm", ENV_ID, overrides={"env_kwargs.position_scale": 2.0})
    assert hp["env_kwargs"]["position_scale"] == 2.0 and hp["env_kwargs"]["setpoint_interval"] == 50.0
    with pytest.raises(ConfigError, match="'gamma' is not a mapping key"):
        load_hyperparams("ppo", ENV_ID, overrides={"gamma.x": 1})


#: policy_kwargs strings that must be refused without running anything (issue 23, item 2)
HOSTILE_POLICY_KWARGS = (
    "nn.Tanh.__init__.__globals__['__builtins__']['__import__']('os').system('touch {marker}')",
    "dict(a=__import__('os').system('touch {marker}'))",
    "dict(activation_fn=nn.Tanh.__class__.__subclasses__(nn.Tanh))",
    "[c for c in ().__class__.__base__.__subclasses__()]",
    "open('{marker}', 'w')",
    "dict(**{{'a': 1}})",
    "(lambda: 1)()",
    "nn.Module",
    "nn.functional",
    "2 ** 1000000",
)


@pytest.mark.parametrize("text", HOSTILE_POLICY_KWARGS)
def test_policy_kwargs_cannot_run_code(tmp_path, capsys, text):
    """A recipe's policy_kwargs is parsed by a grammar that cannot execute: refused by name, nothing ran, no run
    folder written, through --params and through a recipe file."""
    marker = tmp_path / "PWNED"
    text = text.format(marker=marker)
    out = tmp_path / "run"
    _refused(capsys, ["--algo", "ppo", "--params", f"policy_kwargs={text!r}" if "'" not in text else
                      f'policy_kwargs="{text}"', "--run-dir", str(out)], "policy_kwargs")
    recipe = tmp_path / "evil.yml"
    recipe.write_text(f"default:\n  n_envs: 2\n  policy_kwargs: {json.dumps(text)}\n")
    _refused(capsys, ["--algo", "ppo", "--config", str(recipe), "--run-dir", str(out)], "policy_kwargs", "not allowed")
    assert not marker.exists() and not out.exists()


def test_policy_kwargs_grammar_reads_every_shipped_recipe():
    """The whitelist grammar reads every shipped recipe's policy_kwargs (activation classes resolved)."""
    import torch.nn as nn

    from baselines.rl.algos import ACTIVATIONS, parse_policy_kwargs, policy_kwargs

    seen = 0
    for name in packaged_recipes():
        for block in read_recipe(RECIPES / f"{name}.yml").values():
            if isinstance(block, dict) and isinstance(block.get("policy_kwargs"), str):
                kw = policy_kwargs(block["policy_kwargs"])
                assert "net_arch" in kw
                if "activation_fn" in kw:  # the class the text names (nn.Tanh, nn.ReLU, ...)
                    named = block["policy_kwargs"].split("activation_fn=")[1].split(",")[0].split(")")[0]
                    assert kw["activation_fn"] is getattr(nn, named.rsplit(".", 1)[-1]), (name, named)
                seen += 1
    assert seen >= 10
    assert parse_policy_kwargs("dict(net_arch=dict(pi=[64], vf=[64]), activation_fn=th.nn.ReLU, x=-1.5, y=None, "
                               "z=(1, 'a'), w={'k': True})") == {
        "net_arch": {"pi": [64], "vf": [64]}, "activation_fn": nn.ReLU, "x": -1.5, "y": None, "z": (1, "a"),
        "w": {"k": True}}
    assert all(isinstance(getattr(nn, a), type) for a in ACTIVATIONS)
    assert policy_kwargs({"activation_fn": "torch.nn.GELU", "optimizer_class": "RMSprop"})["activation_fn"] is nn.GELU
    with pytest.raises(ConfigError, match=r"nn\.Module, which is not allowed"):
        policy_kwargs({"activation_fn": "Module"})


def test_sweep_search_space_cannot_run_code(tmp_path):
    """``dp-gym sweep`` checks every choice through the same grammar before any trial (no Ray needed)."""
    from baselines.rl.sweep import check_search_space, read_search_space

    marker = tmp_path / "PWNED"
    space = tmp_path / "space.yml"
    evil = f"dict(a=__import__('os').system('touch {marker}'))"
    space.write_text(f"policy_kwargs: {{choice: [{json.dumps('dict(net_arch=[8])')}, {json.dumps(evil)}]}}\n")
    spec = read_search_space("ppo", None, space)
    with pytest.raises(ConfigError, match="is not allowed"):
        check_search_space("ppo", ENV_ID, None, {}, spec)
    assert not marker.exists()


def test_env_and_n_envs_checked_before_the_run_folder(tmp_path, capsys):
    """Issue 23, item 8: an unknown or non-dp_gym --env, an empty one, or n_envs=1e8: refused by name, no folder."""
    out = tmp_path / "run"
    for env, words in (("dp_gym/NoSuch-v0", ["--env 'dp_gym/NoSuch-v0' is not registered"]),
                       ("CartPole-v1", ["not a dp_gym env id"]), ("", ["--env must be a registered dp_gym id"])):
        _refused(capsys, ["--algo", "ppo", "--env", env, "--run-dir", str(out)], *words)
    _refused(capsys, ["--algo", "ppo", "--params", "n_envs=1e8", "--run-dir", str(out)], "n_envs must be an integer in")
    from baselines.rl.train import train

    with pytest.raises(ConfigError, match="not registered"):
        train("ppo", "dp_gym/NoSuch-v0", None, {"n_timesteps": 64}, out, progress_bar=False)
    assert not out.exists()


def test_every_recipe_says_what_rl_zoo3_drops():
    """Issue 23, item 14: rl_zoo3 ignores the dp_gym: block; each shipped recipe's header names what is lost."""
    for name in packaged_recipes():
        text = (RECIPES / f"{name}.yml").read_text()
        head = " ".join(line.lstrip("# ") for line in text.splitlines() if line.startswith("#"))
        assert "rl_zoo3 ignores the `dp_gym:` block" in head, name
        hp = load_hyperparams(ZOO_ALGO.get(name, name.split("_")[0]), ENV_ID, name)
        assert f"'{hp['observation']}' observation pipeline" in head, name
        assert ("domain randomisation" in head) == bool(hp["randomization"]), name
        assert ("residual on the reference policy" in head) == (hp["residual"] != "none"), name
        assert ("cloned start" in head) == (hp["bc_teacher"] != "none"), name
