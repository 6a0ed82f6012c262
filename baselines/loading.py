"""Policies by name or path: the built-in laws, trained SB3 models with their statistics, and
residual policies trained by random search (:mod:`baselines.residual`; plain arrays).

SB3 model files are pickles: load them only from sources you trust.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from quadform_env.task.config import build_task

from .analytic import IntegralPolicy, load_tuned_gains, tuned_gains_path
from .consensus import ConsensusPolicy
from .simple import RandomPolicy, ZeroPolicy
from .suites import policy_options

#: Built-in policies by name: the three consensus laws, the law with integral action, the law with
#: the gains tuned on the ``standard`` (``tuned``) or ``robust`` suite (``tuned:robust``), two trivial
#: ones, and the centralised ``mpc`` oracle (:mod:`baselines.mpc`: the board's ceiling, never an
#: analytic baseline).
BUILTIN_POLICIES = (
    "feedforward", "joint", "printed", "integral", "tuned", "tuned:robust", "tuned-integral:robust", "zero", "random",
    "mpc", "cbf", "cbf:tuned", "apf",
)  # fmt: skip

#: The analytic baselines ``quadform eval`` compares every policy with (best of them per suite).
ANALYTIC_BASELINES = ("feedforward", "integral", "tuned", "tuned:robust", "tuned-integral:robust")
#: The collision-avoiding laws (:mod:`baselines.safety`: the paper's law through the CBF filter,
#: the law with the gains tuned on ``standard`` through it, and the paper's law through the
#: potential field), analytic baselines of the suites with obstacles only.
SAFETY_BASELINES = ("cbf", "cbf:tuned", "apf")
#: Centralised oracles scored apart, as the board's ceiling (:mod:`baselines.mpc`); never a baseline.
CEILING_POLICIES = ("mpc",)

#: Other saved-policy formats: name → (detects(path) -> bool, load(path, action_mode) ->
#: (policy, env_options, team_policy)). Training back ends register theirs (layers above this
#: one), e.g. RLlib checkpoints via :func:`training.rllib.policy.register`; the format registered
#: last is tried first, so a back end's own loader comes before the exported network
#: (:mod:`baselines.exported`) that its runs also hold.
POLICY_FORMATS: dict = {}


def register_policy_format(name: str, detects, load) -> None:
    """Let :func:`resolve_policy` load a saved-policy format it does not know itself."""
    POLICY_FORMATS[name] = (detects, load)


def is_rllib_checkpoint(path) -> bool:
    """Whether ``path`` is an RLlib checkpoint or a run folder holding one."""
    path = Path(path)
    return (path / "rllib_checkpoint.json").is_file() or (path / "checkpoint" / "rllib_checkpoint.json").is_file()


#: SB3 algorithms quadform trains and loads, by the name ``config.yaml`` records.
SB3_ALGORITHMS = ("ppo", "sac")


class SB3Policy:
    """An SB3 model, with the ``VecNormalize`` whose statistics it was trained with (or None).

    Observations go through SB3's own ``VecNormalize.normalize_obs`` (statistics frozen), then
    the model's deterministic ``predict``. ``normalization_path`` says which statistics file
    is used (``None``: raw observations).
    """

    def __init__(self, model, normalizer=None, normalization_path: Path | None = None) -> None:
        self.model = model
        self.normalizer = normalizer
        self.normalization_path = normalization_path

    @classmethod
    def load(cls, path: str | Path, env_options: dict | None = None, normalization=None) -> SB3Policy:
        """Load ``model.zip`` (or a run folder holding one) and its normalisation statistics.

        The algorithm (PPO or SAC) is read from the model file itself. ``normalization``
        says where the observation statistics come from:

        - ``None`` (default): the run folder's ``vecnormalize.pkl`` (``best_vecnormalize.pkl``
          beside a ``best_*.zip``); when there is none, a warning says that the policy sees
          raw observations;
        - a path: that ``VecNormalize`` file;
        - ``False`` or ``"none"``: no statistics (no warning).

        ``env_options`` rebuild the env the statistics belong to.

        Raises:
            FileNotFoundError: no model (or no statistics file at the given path).
            ValueError: a file that holds no SB3 model of PPO or SAC, or statistics that do
                not load (the message names the file).
        """
        path = Path(path)
        folder = path if path.is_dir() else path.parent
        model_path = folder / "model.zip" if path.is_dir() else path
        if not model_path.is_file():
            raise FileNotFoundError(f"no SB3 model at {model_path}")
        algo = algorithm_of_model(model_path)
        recorded = read_run_config(folder).get("algo")
        if recorded is not None and str(recorded).lower() != algo:
            raise ValueError(
                f"{model_path} holds a {algo.upper()} model but {folder / 'config.yaml'} says {recorded!r}"
            )
        from stable_baselines3 import PPO, SAC

        try:
            model = {"ppo": PPO, "sac": SAC}[algo].load(model_path, device="cpu")
        except Exception as error:  # a damaged zip: SB3 raises whatever its readers raise
            raise ValueError(
                f"cannot load the {algo.upper()} model {model_path}: {type(error).__name__}: {error}"
            ) from error
        stats = _statistics_path(folder, model_path, normalization)
        if stats is None:
            return cls(model, None, None)
        return cls(model, _load_normalizer(stats, model, env_options or {}), stats)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float64)
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        return self.model.predict(np.asarray(obs, dtype=np.float32), state, episode_start, deterministic=deterministic)


def algorithm_of_model(model_path: str | Path) -> str:
    """``"ppo"`` or ``"sac"``: the algorithm of an SB3 model zip, read from the zip's ``data``
    (the policy class and the algorithm's own hyperparameters), without loading it."""
    import json
    import zipfile

    model_path = Path(model_path)
    try:
        with zipfile.ZipFile(model_path) as archive:
            data = json.loads(archive.read("data"))
    except zipfile.BadZipFile:
        raise ValueError(f"{model_path} is not an SB3 model file (not a zip archive)") from None
    except KeyError:
        raise ValueError(f"{model_path} holds no SB3 model (the zip has no 'data' entry)") from None
    except (ValueError, UnicodeDecodeError) as error:
        raise ValueError(f"{model_path} holds no readable SB3 model data: {error}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{model_path} holds no readable SB3 model data")
    policy = data.get("policy_class")
    module = policy.get("__module__", "") if isinstance(policy, dict) else ""
    if module.startswith("stable_baselines3.sac") or "target_entropy" in data:
        return "sac"
    if "clip_range" in data and "n_epochs" in data:
        return "ppo"
    raise ValueError(
        f"{model_path} holds an SB3 model that is neither PPO nor SAC (policy from {module or 'an unknown module'})"
    )


def is_finished_run(folder: Path) -> bool:
    """A run folder with its ``config.yaml`` and a final policy (SB3's ``model.zip``, the
    ``policy.npz`` of :mod:`training.ars`, or an exported network's ``policy_export.npz``)."""
    folder = Path(folder)
    finals = ("model.zip", "policy.npz", "policy_export.npz")
    return (folder / "config.yaml").is_file() and any((folder / f).is_file() for f in finals)


def named_runs(specs, flag: str) -> dict[str, list[Path]]:
    """``{name: run folders}`` of command-line groups ``[NAME, RUN, RUN, …]`` (an ``append`` option
    ``flag`` with ``nargs="+"``); a group without a run or a folder that is not a finished run
    (:func:`is_finished_run`) raises ``ValueError`` naming ``flag`` and the group."""
    runs: dict[str, list[Path]] = {}
    for spec in specs:
        if len(spec) < 2:
            raise ValueError(f"{flag} {spec[0]} names no run folder")
        folders = [Path(p) for p in spec[1:]]
        missing = [str(p) for p in folders if not is_finished_run(p)]
        if missing:
            raise ValueError(
                f"{flag} {spec[0]}: not a finished run folder (config.yaml and model.zip or policy.npz): {missing}"
            )
        runs[spec[0]] = folders
    return runs


def read_run_config(folder: str | Path) -> dict:
    """The run folder's ``config.yaml`` as a mapping (``{}`` when there is none); a file that
    is not YAML or not a mapping raises ``ValueError`` naming it."""
    import yaml

    config = Path(folder) / "config.yaml"
    if not config.is_file():
        return {}
    try:
        data = yaml.safe_load(config.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as error:
        raise ValueError(f"{config} is not valid YAML: {' '.join(str(error).split())}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"{config} must hold a mapping (algo, env_kwargs, ...), got a {type(data).__name__}")
    env_kwargs = data.get("env_kwargs", {})
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ValueError(f"{config}: env_kwargs must be a mapping, got {env_kwargs!r}")
    return data


def _statistics_path(folder: Path, model_path: Path, normalization) -> Path | None:
    """The VecNormalize file to use (see :meth:`SB3Policy.load`), or None."""
    import warnings

    if normalization is False or (isinstance(normalization, str) and normalization.lower() == "none"):
        return None
    if normalization is not None:
        stats = Path(normalization)
        if not stats.is_file():
            raise FileNotFoundError(f"no normalisation statistics file at {stats}")
        return stats
    stats = folder / ("best_vecnormalize.pkl" if model_path.name.startswith("best_") else "vecnormalize.pkl")
    if stats.is_file():
        return stats
    warnings.warn(
        f"no normalisation statistics beside {model_path} ({stats.name} not found): the policy sees raw observations; "
        "pass the statistics file explicitly if it was trained with VecNormalize",
        stacklevel=3,
    )
    return None


def _load_normalizer(stats: Path, model, env_options: dict):
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        normalizer = VecNormalize.load(str(stats), _stats_env(model, env_options))
    except Exception as error:  # unpickling garbage raises anything from EOFError to KeyError
        raise ValueError(
            f"{stats} is not a VecNormalize statistics file of this model: {type(error).__name__}: {error}"
        ) from error
    normalizer.training = False
    normalizer.norm_reward = False
    return normalizer


def _stats_env(model, env_options: dict):
    """A VecEnv with the model's observation space, for ``VecNormalize.load``: the shared-policy
    VecEnv for a follower policy, the team env for a team policy."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from quadform_env.envs.gym_team import FormationTeamEnv
    from quadform_env.envs.sb3 import FormationVecEnv

    options = policy_options(env_options)
    if is_team_policy(model, options):
        return DummyVecEnv([lambda: FormationTeamEnv(**options)])
    return FormationVecEnv(num_teams=1, **options)


def is_team_policy(model, env_options: dict) -> bool:
    """True if ``model`` takes the whole team's observation rather than one follower's."""
    return model.observation_space.shape[0] != build_task(**policy_options(env_options)).layout.size


def is_residual_run(path) -> bool:
    """Whether ``path`` is a residual policy trained by random search (``training.ars``): a run
    folder whose ``config.yaml`` says ``algo: ars``, or a ``.npz`` file in one."""
    path = Path(path)
    if not (path.is_dir() or path.suffix == ".npz"):
        return False
    return str(read_run_config(path if path.is_dir() else path.parent).get("algo", "")).lower() == "ars"


def load_residual_run(path, action_mode: str = "snap") -> tuple[object, dict, bool]:
    """A residual run's ``(policy, env_options, team_policy)``: its ``policy.npz`` (or the ``.npz``
    given) on top of the base law its ``config.yaml`` names, with the options it was trained with
    (snap actions, whatever ``action_mode`` asks: the residual acts on the base law's snap)."""
    from .residual import ResidualPolicy

    path = Path(path)
    config = read_run_config(path if path.is_dir() else path.parent)
    base_name = config.get("base")
    if base_name not in BUILTIN_POLICIES:
        raise ValueError(f"{path}: config.yaml names no built-in base law (base: {base_name!r})")
    weights = path / "policy.npz" if path.is_dir() else path
    if not weights.is_file():
        raise FileNotFoundError(f"no residual policy at {weights}")
    base, _, base_options, _ = resolve_policy(base_name)
    options = base_options | policy_options(config.get("env_kwargs") or {})
    return ResidualPolicy.load(weights, base, base_name), options, False


register_policy_format("residual (random search)", is_residual_run, load_residual_run)


def _register_episodic() -> None:
    from .held import is_episodic_run, load_episodic_run

    register_policy_format("episodic (one decision per episode)", is_episodic_run, load_episodic_run)


_register_episodic()


def load_exported_policy(path, action_mode: str = "snap") -> tuple[object, dict, bool]:
    """An exported network's ``(policy, env_options, team_policy)`` (:mod:`baselines.exported`):
    the options it was trained with (its action mode, whatever ``action_mode`` asks), one
    follower's observation per row."""
    from .exported import ExportedPolicy

    policy = ExportedPolicy.load(path)
    options = {"action_mode": action_mode} | policy_options(policy.env_options)
    size = build_task(**options).layout.size
    if policy.input_size != size:
        raise ValueError(
            f"{path}: the exported policy takes {policy.input_size} inputs, its task's followers see {size}"
        )
    return policy, options, False


def _register_exported() -> None:
    from .exported import has_export

    register_policy_format("exported network", has_export, load_exported_policy)


_register_exported()


def tuned_policy(task, suite: str = "standard") -> ConsensusPolicy:
    """The ``feedforward`` law with the gains tuned on ``suite`` (``baselines/tuned/<suite>.json``)."""
    gains = load_tuned_gains(tuned_gains_path(suite))
    policy = ConsensusPolicy.for_task(task, "feedforward")
    policy.gains = gains
    return policy


def _safety_policy(name: str, nominal, action_mode: str, nominal_options: dict | None = None):
    """The filter ``name`` of :data:`~baselines.safety.FILTERS` around ``nominal`` (None: the
    paper's law); it acts in snap mode and binds to each scenario's task."""
    from .safety import FILTERS

    if action_mode != "snap":
        raise ValueError(f"the {name} law acts in snap mode, got action_mode {action_mode!r}")
    options = nominal_options or {}
    return FILTERS[name](
        nominal,
        nominal_mode=None if nominal is None else options.get("action_mode", "snap"),
        # a policy scored blind among obstacles (trained in free space) gets the layout it knows
        nominal_sees_obstacles=options.get("obstacle_block") is not False,
    )


def filtered(spec: str, policy, name: str, env_options: dict, team_policy: bool):
    """``(policy, name, env_options, team_policy)`` of a resolved policy wrapped in the safety
    filter ``spec`` (``cbf`` or ``apf``): the wrapper acts in snap mode, so the options say so, and
    it keeps the wrapped policy's residual scale and action mode for its nominal command."""
    from .safety import FILTERS

    if spec not in FILTERS:
        raise ValueError(f"unknown safety filter {spec!r}; choose one of {sorted(FILTERS)}")
    if team_policy:
        raise ValueError("a safety filter wraps per-follower policies, not a team policy")
    if name in SAFETY_BASELINES:
        raise ValueError(f"{name!r} already is a filtered law")
    wrapper = _safety_policy(spec, policy, "snap", env_options)
    return wrapper, f"{spec}({name})", dict(env_options, action_mode="snap", obstacle_block=None), False


def _mpc_policy(action_mode: str):
    """The ``mpc`` ceiling (:class:`~baselines.mpc.MPCPolicy`), which acts in snap mode only."""
    if action_mode != "snap":
        raise ValueError(f"the mpc ceiling acts in snap mode, got action_mode {action_mode!r}")
    from .mpc import MPCPolicy

    return MPCPolicy()


def resolve_policy(spec: str, action_mode: str = "snap", normalization=None) -> tuple[object, str, dict, bool]:
    """``(policy, name, env_options, team_policy)`` for a policy name (:data:`BUILTIN_POLICIES`)
    or the path of a trained model or run folder (which contributes the options it was
    trained with, from its ``config.yaml``). ``normalization``: see :meth:`SB3Policy.load`."""
    task = build_task(action_mode=action_mode)
    builtin: dict[str, Callable[[], object]] = {
        "zero": lambda: ZeroPolicy(task.action_size),
        "random": lambda: RandomPolicy(seed=0, action_size=task.action_size),
    }
    for variant in ("feedforward", "joint", "printed"):
        builtin[variant] = lambda v=variant: ConsensusPolicy.for_task(task, v)
    builtin["integral"] = lambda: IntegralPolicy.for_task(task)
    for name, tuned_on in (("tuned", "standard"), ("tuned:robust", "robust")):
        builtin[name] = lambda s=tuned_on: tuned_policy(task, s)
    builtin["tuned-integral:robust"] = lambda: IntegralPolicy.for_task(
        task, load_tuned_gains(tuned_gains_path("robust", "integral"))
    )
    builtin["mpc"] = lambda: _mpc_policy(action_mode)
    builtin["cbf"] = lambda: _safety_policy("cbf", None, action_mode)
    builtin["cbf:tuned"] = lambda: _safety_policy("cbf", tuned_policy(task, "standard"), action_mode)
    builtin["apf"] = lambda: _safety_policy("apf", None, action_mode)
    if spec in builtin:
        return builtin[spec](), spec, {"action_mode": action_mode}, False
    policy, name, options, team = _trained_policy(spec, action_mode, normalization)
    if not trained_among_obstacles(Path(spec)):  # trained in free space: among obstacles, the layout it knows
        options.setdefault("obstacle_block", False)
    return policy, name, options, team


def trained_among_obstacles(path: Path) -> bool:
    """Whether the run of ``path`` (a run folder or a file in one) trained in a world with obstacles:
    its ``config.yaml`` names ``obstacles`` in its options or an obstacles env id."""
    config = read_run_config(path if path.is_dir() else path.parent)
    options = {**(config.get("env_kwargs") or {}), **(config.get("task_options") or {})}
    return bool(options.get("obstacles")) or "Obstacles" in str(config.get("env_id", ""))


def _trained_policy(spec: str, action_mode: str, normalization) -> tuple[object, str, dict, bool]:
    """:func:`resolve_policy` for a path."""
    path = Path(spec)
    if not path.exists():
        raise ValueError(f"unknown policy {spec!r}: not one of {sorted(BUILTIN_POLICIES)} and no such file or folder")
    for format_name, (detects, load) in reversed(POLICY_FORMATS.items()):  # the last registered first
        if detects(path):
            if normalization is not None:
                raise ValueError(
                    f"{path} is a {format_name} policy, which carries its own observation statistics; "
                    "normalization applies to SB3 models only"
                )
            policy, options, team = load(path, action_mode)
            return policy, str(path), options, team
    if is_rllib_checkpoint(path):
        raise ValueError(
            f"{path} is an RLlib checkpoint: register its loader first (training.rllib.policy.register(); "
            "needs the [rllib] extra)"
        )
    folder = path if path.is_dir() else path.parent
    options = {"action_mode": action_mode}
    options |= policy_options(read_run_config(folder).get("env_kwargs") or {})
    policy = SB3Policy.load(path, options, normalization)
    return policy, str(path), options, is_team_policy(policy.model, options)
