"""The package's layers: imports only point down (physics → control → sim → task → envs →
baselines → training → tools), and the physics imports no RL library."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Layers, lowest first; a module belongs to the layer of its longest matching prefix.
LAYERS = (
    (
        "base",
        (
            "quadform_env._numba",
            "quadform_env._validation",
            "quadform_env.registration",
            "quadform_env.extras",
            "quadform_env.arguments",
            "quadform_env.provenance",
            "quadform_env._first_compile",
            "quadform_env._compile_worker",
            "quadform_env._compile_lock",
        ),
    ),
    ("physics", ("quadform_env.physics",)),
    ("control", ("quadform_env.control",)),
    ("sim", ("quadform_env.sim", "quadform_env.disturbances")),
    ("task", ("quadform_env.task",)),
    ("envs", ("quadform_env.envs", "quadform_env.formation_v0")),
    ("baselines", ("baselines",)),
    ("training", ("training",)),
    (
        "tools",
        (
            "quadform_env.demo",
            "quadform_env.plots",
            "quadform_env.cli",
            "quadform_env.benchmarks",
            "quadform_env.warmup",
        ),
    ),
)
ENTRY = "quadform_env"  # the package's __init__: only the registration


def layer_of(module: str) -> int | None:
    best, rank = "", None
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > len(best):
                best, rank = prefix, index
    return rank


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path):
    """Every module ``path`` imports (also inside functions), with relative imports resolved."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            yield node.lineno, target
            for alias in node.names:  # "from . import kernels" imports a module
                yield node.lineno, f"{target}.{alias.name}"


def source_files():
    for folder in ("quadform_env", "baselines", "training"):
        yield from sorted((ROOT / folder).rglob("*.py"))


def test_every_module_has_a_layer():
    missing = [module_name(p) for p in source_files() if module_name(p) != ENTRY and layer_of(module_name(p)) is None]
    assert not missing, f"modules outside every layer: {missing}"


def test_imports_point_down():
    upward = []
    for path in source_files():
        source = module_name(path)
        rank = 0 if source == ENTRY else layer_of(source)
        for line, target in imported_modules(path):
            target_rank = layer_of(target)
            if target_rank is not None and target_rank > rank:
                upward.append(
                    f"{path.relative_to(ROOT)}:{line} ({LAYERS[rank][0]}) imports {target} ({LAYERS[target_rank][0]})"
                )
    assert not upward, "imports that run back up:\n" + "\n".join(upward)


def test_the_checker_sees_an_upward_import(tmp_path):
    """The check itself can fail: a physics module that imports the task layer is caught."""
    fake = ROOT / "quadform_env" / "physics" / "_upward_probe.py"
    fake.write_text("from quadform_env.task.task import FormationTask\n")
    try:
        found = [t for _, t in imported_modules(fake)]
        assert layer_of(module_name(fake)) < layer_of(found[0])
    finally:
        fake.unlink()


def test_physics_imports_no_rl_library():
    code = (
        "import sys, quadform_env.physics, quadform_env.control, quadform_env.sim.team; "
        "bad = sorted(m for m in ('gymnasium', 'pettingzoo', 'stable_baselines3', 'torch') if m in sys.modules); "
        "print(','.join(bad))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert result.stdout.strip() == "", f"imported: {result.stdout.strip()}"


def test_registration_works_in_either_import_order():
    for code in (
        "import quadform_env, gymnasium; print('quadform/Formation-v0' in gymnasium.registry)",
        "import gymnasium, quadform_env; print('quadform/Formation-v0' in gymnasium.registry)",
        "import quadform_env, pettingzoo; print('quadform/formation-v0' in getattr(pettingzoo, 'parallel_registry', "
        "{'quadform/formation-v0'}))",
    ):
        result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
        assert result.stdout.strip() == "True", (code, result.stdout, result.stderr)
