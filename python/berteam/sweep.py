"""Experiment sweeps on Ray: every (setting, seed) of `fixed`, `coevolve` or `compare` as a Ray
task running the Rust experiment in its worker process (no subprocess, no files), results
gathered as dicts (what `results.json` holds).

>>> import ray
>>> from berteam.sweep import sweep
>>> ray.init(num_cpus=2)
>>> results = sweep("fixed", [{"games": 3000}, {"games": 3000, "ipw_cap": 5.0}], seeds=[0, 1])

`settings` override the library defaults key by key (nested dicts merge; for `compare` they
apply to every algorithm's config, `"eval"` to the evaluation); unknown keys raise
`ValueError` in the task, as the Rust side refuses them.
"""

from __future__ import annotations

import copy
import json
from typing import Any, Dict, Iterable, List, Mapping, Optional

from berteam import _core

KINDS = ("fixed", "coevolve", "compare")


def defaults(kind: str, preset: Optional[str] = None) -> Dict[str, Any]:
    """The library defaults of an experiment's settings; for `coevolve`, of `preset`
    (`"capture"`, the default, or `"recorded"`, the research's recorded run)."""
    return json.loads(_core.default_config(kind, preset))


def _merge(base: Any, override: Any) -> Any:
    if isinstance(base, dict) and isinstance(override, Mapping):
        out = dict(base)
        for k, v in override.items():
            out[k] = _merge(base[k], v) if k in base else v
        return out
    return copy.deepcopy(override)


def settings_for(
    kind: str, overrides: Mapping[str, Any], seed: int, preset: Optional[str] = None
) -> Dict[str, Any]:
    """The full settings of one task: the defaults (of `preset`, for `coevolve`), then
    `overrides`, then the seed."""
    if kind not in KINDS:
        raise ValueError(f"unknown experiment {kind!r}: one of {KINDS}")
    base = defaults(kind, preset)
    if kind == "fixed":
        return _merge(base, {**overrides, "seed": seed})
    if kind == "coevolve":
        given = overrides.get("config", {})
        config = _fit_inputs(_merge(base["config"], {**given, "seed": seed}), given)
        config = _fit_population(config, given)
        return {"config": config, "analysis": _merge(base["analysis"], overrides.get("analysis", {}))}
    per_config = {k: v for k, v in overrides.items() if k != "eval"}
    configs = [_fit_inputs(_merge(c, {**per_config, "seed": seed}), per_config) for c in base["configs"]]
    return {"configs": configs, "eval": _merge(base["eval"], overrides.get("eval", {})), "seed": seed}


def _fit_inputs(config: Dict[str, Any], given: Mapping[str, Any]) -> Dict[str, Any]:
    """Sets the learners' observation length to the game's when the overrides change the game
    but name no length themselves (as the CLI does from `--config`): another team size gives
    another observation (`21 + 8·(2k − 1)` values)."""
    if "game" not in given:
        return config
    length = _core.Game(json.dumps(config["game"]), "custom_rew2").obs_len
    ppo, dqn = given.get("ppo", {}), given.get("dqn") or {}
    if isinstance(config.get("ppo"), dict) and "obs_len" not in ppo.get("net", {}):
        config["ppo"]["net"]["obs_len"] = length
    if isinstance(config.get("dqn"), dict) and "obs_len" not in dqn:
        config["dqn"]["obs_len"] = length
    return config


def _fit_population(config: Dict[str, Any], given: Mapping[str, Any]) -> Dict[str, Any]:
    """Sizes BERTeam's network to the population (PPO, DQN and fixed members) unless the
    overrides name its agent count themselves, as the CLI does for `--ppo-agents`."""
    if "num_agents" in (given.get("model") or {}):
        return config
    population = config["ppo_agents"] + config.get("dqn_agents", 0) + len(config["fixed"])
    config["model"]["num_agents"] = population
    return config


def run(kind: str, settings: Mapping[str, Any]) -> Dict[str, Any]:
    """Runs one experiment in this process and returns its results."""
    return json.loads(_core.run_experiment(kind, json.dumps(settings)))


def _train_comparison(config: Mapping[str, Any]) -> bytes:
    """One algorithm of one seed of `compare`, trained: the run as checkpoint bytes."""
    return _core.train_comparison(json.dumps(config))


def _evaluate_comparison(settings: Mapping[str, Any], *runs: bytes) -> Dict[str, Any]:
    """Table 2 of one seed of `compare` from its trained runs (in the order of its configs)."""
    configs, table_eval = json.dumps(settings["configs"]), json.dumps(settings["eval"])
    return json.loads(_core.evaluate_comparison(configs, list(runs), table_eval, settings["seed"]))


def merge_tables(tables: Iterable[Mapping[str, Any]]) -> Dict[str, Any]:
    """One Table 2 of several seeds from tables of `compare` (a sweep's per-seed results, or
    `results.json` files of `berteam compare`), each of its own seeds, the same algorithms at
    the same generation: what `berteam compare --merge` writes. Each seed keeps its A[Elo] and
    interval; rows get the mean and (population) spread over seeds."""
    return json.loads(_core.merge_comparison(json.dumps(list(tables))))


def sweep(
    kind: str,
    settings: Iterable[Mapping[str, Any]] = ({},),
    seeds: Iterable[int] = (0,),
    num_cpus: Optional[float] = 1,
    preset: Optional[str] = None,
) -> List[Dict[str, Any]]:
    """Runs every (setting, seed) pair as a Ray task (`ray.init` first, or Ray starts a local
    cluster), each from the defaults of `preset` for `coevolve`; returns `[{"settings": ...,
    "seed": ..., "results": ...}]` in order.

    For `compare`, each algorithm of each (setting, seed) trains in its own task and one more
    task per (setting, seed) plays the evaluation on the trained runs (passed between tasks
    as checkpoint bytes), so a seed's four algorithms train side by side; the results equal
    `run("compare", ...)`'s."""
    import ray

    jobs = [(s, seed, settings_for(kind, s, seed, preset)) for s in settings for seed in seeds]
    if kind == "compare":
        train = ray.remote(num_cpus=num_cpus)(_train_comparison)
        evaluate = ray.remote(num_cpus=num_cpus)(_evaluate_comparison)
        refs = [evaluate.remote(full, *[train.remote(c) for c in full["configs"]]) for _, _, full in jobs]
    else:
        task = ray.remote(num_cpus=num_cpus)(run)
        refs = [task.remote(kind, full) for _, _, full in jobs]
    return [
        {"settings": dict(s), "seed": seed, "results": result}
        for (s, seed, _), result in zip(jobs, ray.get(refs))
    ]
