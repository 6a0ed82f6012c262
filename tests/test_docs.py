"""The docs: generated tables equal their JSON, the code in them runs, the README is a front page.

- ``docs/generate.py --check`` passes on the repository, and fails (naming the block) on a copy
  in which one number of a generated block was changed;
- every ```python block of README.md and docs/guide/**/*.md runs on its own in a fresh
  process from the repository root (skipped when it needs an extra that is not installed);
- the README is at most 250 lines and holds the two set-up commands, whose parts are the ones
  CI runs;
- no sentence of the README or the guide speaks of how the work went.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GENERATE = ROOT / "docs" / "generate.py"


def _generator():
    spec = importlib.util.spec_from_file_location("quadform_docs_generate", GENERATE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


generator = _generator()


def guide_files() -> list[Path]:
    """README.md, docs/index.md and the guide's pages."""
    files = [ROOT / "README.md", ROOT / "docs" / "index.md", *sorted((ROOT / "docs" / "guide").rglob("*.md"))]
    return [f for f in files if f.is_file()]


# ------------------------------------------------------------------------ generated tables


def test_every_generated_block_equals_its_json():
    stale = generator.stale_blocks()
    assert not stale, "\n".join(generator.describe(block) for block in stale)


def test_check_command_passes_on_the_repository():
    done = subprocess.run([sys.executable, str(GENERATE), "--check"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def _copy_of_the_docs(target: Path) -> Path:
    """The generator, the Markdown files and every JSON source, copied under ``target`` (the
    generator finds its files relative to its own location)."""
    for path in [GENERATE, *generator.markdown_files()]:
        if path.is_file():
            destination = target / path.relative_to(ROOT)
            destination.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, destination)
    for sources, _ in generator.BLOCKS.values():
        for source in sources:
            if (ROOT / source).is_file():
                (target / source).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(ROOT / source, target / source)
    return target / "docs" / "generate.py"


def _first_block_with_a_number(copy_root: Path):
    for path in generator.markdown_files(copy_root):
        if path.is_file():
            for block in generator.find_blocks(path, path.read_text()):
                if re.search(r"\d\.\d", block.body):
                    return path, block
    pytest.skip("no generated block with a number in the docs yet")


def test_check_fails_and_names_the_block_when_a_number_is_changed(tmp_path):
    script = _copy_of_the_docs(tmp_path)
    check = [sys.executable, str(script), "--check"]
    assert subprocess.run(check, capture_output=True, text=True, timeout=120).returncode == 0
    path, block = _first_block_with_a_number(tmp_path)
    lines = path.read_text().split("\n")
    for k in range(block.start + 1, block.end):
        match = re.search(r"\d\.(\d)", lines[k])
        if match:  # one decimal digit of one number, changed
            digit = match[1]
            lines[k] = lines[k][: match.start(1)] + str((int(digit) + 1) % 10) + lines[k][match.end(1) :]
            break
    path.write_text("\n".join(lines))
    done = subprocess.run(check, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert f"block {block.name!r}" in done.stderr and str(path.relative_to(tmp_path)) in done.stderr
    # regenerating restores the block, and the check passes again
    assert subprocess.run([sys.executable, str(script)], capture_output=True, timeout=120).returncode == 0
    assert subprocess.run(check, capture_output=True, text=True, timeout=120).returncode == 0


def test_unknown_names_and_unclosed_blocks_are_errors(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("text\n<!-- generated: no-such-table -->\n<!-- end generated -->\n")
    with pytest.raises(generator.GenerateError, match="unknown generated block 'no-such-table'"):
        generator.find_blocks(page, page.read_text())
    page.write_text("<!-- generated: board -->\n| a |\n")
    with pytest.raises(generator.GenerateError, match="has no"):
        generator.find_blocks(page, page.read_text())
    page.write_text("<!-- generated board -->\n<!-- end generated -->\n")
    with pytest.raises(generator.GenerateError, match="malformed marker"):
        generator.find_blocks(page, page.read_text())
    # the CLI says so in one line, status 2
    script = _copy_of_the_docs(tmp_path / "copy")
    readme = tmp_path / "copy" / "README.md"
    readme.write_text(readme.read_text() + "\n<!-- generated: no-such-table -->\n<!-- end generated -->\n")
    done = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "no-such-table" in done.stderr and "Traceback" not in done.stderr


def test_a_block_is_rendered_between_blank_lines_and_regenerated_in_place(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n<!-- generated: fuzz -->\nold table\n<!-- end generated -->\n\nafter\n")
    text, stale = generator.update_text(page, page.read_text())
    assert [b.name for b in stale] == ["fuzz"]
    assert text.startswith("# Title\n\n<!-- generated: fuzz -->\n\n| minutes |")
    assert text.endswith("\n\n<!-- end generated -->\n\nafter\n")
    again, stale = generator.update_text(page, text)
    assert again == text and stale == []


@pytest.mark.parametrize("name", sorted(generator.BLOCKS))
def test_every_table_names_its_command_machine_and_date(name):
    body = generator.rendered_body(name)
    sources = generator.BLOCKS[name][0]
    for source in sources:
        data = json.loads((ROOT / source).read_text())
        line = generator.provenance_line(source, data)
        assert line in body, f"{name}: no provenance line for {source}"
        assert generator.compact_command(data["command"]) in line and data["machine"] in line
        assert re.match(r"\d{4}-\d{2}-\d{2}", data["date"]), data["date"]


def test_a_command_is_shortened_only_by_an_equivalent_brace_expansion():
    command = "python -m training.leaderboard --entry a runs/a_s0 runs/a_s1 runs/a_s2 --entry b runs/b_s0 --minutes 1 2"
    short = generator.compact_command(command)
    assert short == "python -m training.leaderboard --entry a runs/a_s{0,1,2} --entry b runs/b_s0 --minutes 1 2"
    expanded = subprocess.run(["bash", "-c", f"echo {short}"], capture_output=True, text=True, check=True).stdout
    assert expanded.strip() == command


def test_the_board_is_ranked_by_the_score_against_the_best_analytic_baseline():
    data = json.loads((ROOT / generator.BOARD).read_text())
    rows = generator.board_rows(data)
    standings = [r.standing for r in rows if r.standing is not None]
    assert standings == sorted(standings, reverse=True) and len(standings) >= 2
    # a learned entry's standing is the geometric mean over the suites of its JSON means
    entry = next(r for r in rows if not r.analytic and r.standing is not None)
    means = [data["entries"][entry.name]["suites"][s]["against_best_analytic"]["mean"] for s in data["suites"]]
    assert entry.standing == pytest.approx(float(__import__("numpy").prod(means)) ** (1 / len(means)))
    # the best analytic baseline of each suite scores exactly 1 against itself
    for suite in data["suites"]:
        best = next(r for r in rows if r.analytic and r.name == data["analytic"][suite]["best"])
        assert best.against[suite]["mean"] == 1.0
    # each action mode's zero action on the board is a row with the board's scores
    for mode, per_suite in data["zero_action"].items():
        row = next(r for r in rows if r.name == f"zero action ({mode} mode)")
        assert row.analytic and row.is_zero_action
        assert [row.score[s]["mean"] for s in data["suites"]] == [per_suite[s]["score"] for s in data["suites"]]
    assert "snap" in data["zero_action"]
    # entries without a score against the analytic baselines come last, unranked
    unranked = [r for r in rows if r.standing is None]
    assert rows[len(rows) - len(unranked) :] == unranked


def _with_peers(bench: dict) -> dict:
    """``bench`` as a full run writes it: MPE2's and VMAS's sections (the keys of
    ``benchmarks.suite.bench_mpe2`` and ``bench_vmas``, made-up numbers) and the threaded cold start."""
    rounds = {"ratio": 26.7, "ratio_min": 15.9, "ratio_max": 36.0, "ratio_rounds": [26.7, 15.9, 36.0]}
    mpe = {"agents": 7, "env": "simple_spread_v4", "rounds": 7, "agent_steps_per_s": 3412.0}
    mpe |= {"ours_agent_steps_per_s": 88640.0, "discrete": {"env_steps_per_s": 487.4, "agent_steps_per_s": 3412.0}}
    mpe |= {"continuous": {"env_steps_per_s": 480.0, "agent_steps_per_s": 3360.0}} | rounds
    vmas = {}
    for k, b in enumerate(("1", "16", "256", "1024")):
        vmas[b] = {"agents": 7 * int(b), "agent_steps_per_s": 519.0 * 8**k, "steps_per_s": 519.0 * 8**k / (7 * int(b))}
        vmas[b] |= {"ours_agents": 6 * int(b), "ours_agent_steps_per_s": 1.03e5 * 3**k} | {
            "ratio": 200.5 / 3**k,
            "ratio_min": 127.4 / 3**k,
            "ratio_max": 221.1 / 3**k,
            "ratio_rounds": [1.0],
        }
    threaded = {"threaded_teams": 128, "threaded_first_step_s": 35.4, "threaded_first_step_cpu_s": 35.3}
    cold = bench["cold_start"] | threaded
    return bench | {
        "peers": {"mpe2_simple_spread": mpe, "vmas_simple_spread": vmas, "import_errors": {}},
        "vs_mpe2_simple_spread": mpe["ratio"],
        "vs_vmas": {b: row["ratio"] for b, row in vmas.items()},
        "cold_start": cold,
    }


def test_the_bench_tables_and_chart_show_the_peers_of_a_full_run(tmp_path, monkeypatch):
    bench = json.loads((ROOT / generator.BENCH).read_text())
    full = tmp_path / generator.BENCH
    full.parent.mkdir(parents=True)
    full.write_text(json.dumps(_with_peers(bench)))
    monkeypatch.setattr(generator, "ROOT", tmp_path)
    summary = generator.bench_summary()
    assert "| SB3 VecEnv | 1024 | 2.78 M | VMAS `simple_spread` | 266 k | 7.4× (4.7–8.2×) |" in summary
    mpe_row = "| PettingZoo, the paper's team | 1 | 88.6 k | MPE2 `simple_spread_v4` | 3.41 k | 26.7× (15.9–36.0×) |"
    assert mpe_row in summary
    assert "not installed" not in summary
    text = generator.bench()
    assert "| 256 | 927 k | 33.2 k | 22.3× (14.2–24.6×) |" in text and "128 teams" in text and "35.4 s" in text
    figure = generator.speed_figure(tmp_path / "speed.png")
    assert figure.stat().st_size > 20_000
    # without the peers (a run without the [bench] extra), the tables say so instead of a ratio
    full.write_text(json.dumps(bench | {"peers": {"mpe2_simple_spread": None, "vmas_simple_spread": None}}))
    assert "MPE2 and VMAS not installed for this run: no ratio." in generator.bench_summary()


def test_every_name_in_the_list_of_generated_names_is_implemented():
    listed = re.findall(r"^\| ([a-z0-9-]+) \|", (ROOT / "docs" / "generated_names.md").read_text(), flags=re.M)
    assert listed and set(listed) <= set(generator.BLOCKS), sorted(set(listed) - set(generator.BLOCKS))


def test_the_figures_are_drawn_from_the_json(tmp_path):
    board = generator.board_figure(tmp_path / "board.png")
    speed = generator.speed_figure(tmp_path / "speed.png")
    for figure in (board, speed):
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 20_000
    for name in ("board.png", "speed.png", "robustness.png", "paper_paths.png", "episode.gif"):
        assert (ROOT / "docs" / "figures" / name).is_file(), name
    assert (ROOT / "docs" / "figures" / "episode.gif").stat().st_size < generator.EPISODE_MAX_BYTES


# ------------------------------------------------------------------------- code in the docs

PYTHON_BLOCK = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
#: Extras whose absence skips a snippet (they are not in the main CI environment).
OPTIONAL_MODULES = ("ray", "benchmarl", "torchrl", "tensordict", "vmas", "mpe2")
MISSING_OPTIONAL = re.compile(r"ModuleNotFoundError: No module named '(" + "|".join(OPTIONAL_MODULES) + r")[.']")


#: A snippet that imports one of these packages gets the marker of its extra, whose CI environment
#: runs it (``pytest tests/test_docs.py -m rllib``); in the main environment it is skipped.
EXTRA_OF_SNIPPET = {
    "rllib": re.compile(r"^\s*(import ray\b|from ray\b|from training\.rllib\b|import training\.rllib\b)", re.M),
    "benchmarl": re.compile(r"^\s*(import benchmarl\b|from benchmarl\b|from quadform_env\.envs\.benchmarl\b)", re.M),
}


def python_snippets() -> list:
    params = []
    for path in guide_files():
        for k, match in enumerate(PYTHON_BLOCK.finditer(path.read_text())):
            rel = path.relative_to(ROOT)
            marks = [
                getattr(pytest.mark, extra) for extra, imports in EXTRA_OF_SNIPPET.items() if imports.search(match[1])
            ]
            params.append(pytest.param(rel, match[1], id=f"{rel}[{k}]", marks=marks))
    return params


@pytest.mark.parametrize(("path", "code"), python_snippets())
def test_python_snippet_runs(path, code, tmp_path):
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )  # fmt: skip
    if done.returncode != 0:
        missing = MISSING_OPTIONAL.search(done.stderr)
        if missing:
            pytest.skip(f"needs {missing[1]}, not installed")
        pytest.fail(f"{path}: the snippet failed (exit {done.returncode}):\n{done.stderr[-3000:]}")


def test_the_snippet_runner_finds_blocks_and_skips_only_missing_extras():
    text = "x\n```python\nprint(1)\n```\n\n```bash\nls\n```\n```python\nimport os\n```\n"
    assert [m[1] for m in PYTHON_BLOCK.finditer(text)] == ["print(1)\n", "import os\n"]
    assert MISSING_OPTIONAL.search("ModuleNotFoundError: No module named 'ray'")
    assert MISSING_OPTIONAL.search("ModuleNotFoundError: No module named 'torchrl.envs'")
    assert not MISSING_OPTIONAL.search("ModuleNotFoundError: No module named 'rayon'")
    assert not MISSING_OPTIONAL.search("ModuleNotFoundError: No module named 'quadform_env.nope'")
    assert EXTRA_OF_SNIPPET["rllib"].search("import numpy\nimport ray\n")
    assert EXTRA_OF_SNIPPET["rllib"].search("from training.rllib.config import build_config\n")
    assert not EXTRA_OF_SNIPPET["rllib"].search("import rayon\n# ray.init() in a comment\n")
    assert EXTRA_OF_SNIPPET["benchmarl"].search("from quadform_env.envs.benchmarl import QuadformTask\n")


def test_every_extra_environment_has_snippets_to_run():
    """The RLlib and BenchMARL quick starts exist and are marked for their CI environments."""
    marked = {extra: 0 for extra in EXTRA_OF_SNIPPET}
    for param in python_snippets():
        for mark in param.marks:
            marked[mark.name] += 1
    assert all(count >= 1 for count in marked.values()), marked


# --------------------------------------------------------------------------- the front page

#: The README's two set-up commands: run the main job; install the test tools and pass the tests.
SETUP_COMMANDS = (
    "python3 -m venv .venv && . .venv/bin/activate && pip install torch==2.13.0 && pip install -e . && quadform demo",
    'python3 -m venv .venv && . .venv/bin/activate && pip install torch==2.13.0 && pip install -e ".[test]" '
    "&& python -m pytest -q -n 2 --dist loadfile",
)


def test_the_readme_is_a_front_page_of_at_most_250_lines():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 250, len(lines)


def test_the_readme_holds_both_set_up_commands_and_ci_runs_their_parts():
    readme = (ROOT / "README.md").read_text().splitlines()
    for command in SETUP_COMMANDS:
        assert command in readme, f"the README lacks the set-up command on a line of its own: {command}"
    ci = (ROOT / ".ci" / "run").read_text()
    ci_lines = [line.strip() for line in ci.splitlines()]
    # the same torch pin
    pins = set(re.findall(r"pip install --quiet torch==([\w.]+)", ci))
    assert pins == {"2.13.0"}, pins
    for command in SETUP_COMMANDS:
        assert re.findall(r"pip install torch==([\w.]+)", command) == ["2.13.0"]
    # the test command, verbatim; the extras it needs are among those CI installs
    test_command = SETUP_COMMANDS[1].rsplit(" && ", 1)[1]
    assert test_command in ci_lines
    installed = re.search(r'pip install --quiet -e "\.\[([\w,]+)\]"', ci)[1].split(",")
    assert "test" in installed
    # the main job runs in CI (from the installed wheel)
    assert re.search(r"\$cli demo\b", ci) and SETUP_COMMANDS[0].endswith("&& quadform demo")


#: Phrases of a development log, not of user docs.
PROCESS_PHRASES = (
    "this stop",
    "earlier stop",
    "before the stop",
    "the stop's",
    "the run before",
    "the runs before",
    "today",
    "this session",
    "earlier session",
    "yesterday",
    "this morning",
    "tonight",
    "helper",
    "coordinator",
)


def test_no_sentence_speaks_of_the_development_process():
    pattern = re.compile(r"\b(" + "|".join(re.escape(p) for p in PROCESS_PHRASES) + r")\b", re.I)
    found = []
    for path in guide_files():
        for number, line in enumerate(path.read_text().splitlines(), start=1):
            for match in pattern.finditer(line):
                found.append(f"{path.relative_to(ROOT)}:{number}: {match[0]!r} in {line.strip()[:100]!r}")
    assert not found, "\n".join(found)


# ------------------------------------------------------------------------------ the ceiling


def test_the_ceiling_rows_are_the_oracles_scores_over_the_best_analytic_law():
    """Each suite's row of the ceiling block holds the mpc score of the JSON and its ratio to that
    suite's best analytic baseline; the README's board summary carries the same ratios."""
    scores = json.loads((ROOT / "baselines" / "analytic_scores.json").read_text())
    text, summary = generator.ceiling(), generator.board_summary()
    for suite, entry in scores["ceiling"]["suites"].items():
        mpc = entry["policies"]["mpc"]["score"]
        best = scores["suites"][suite]["best"]
        ratio = mpc / scores["suites"][suite]["baselines"][best]["score"]
        row = next(line for line in text.splitlines() if line.startswith(f"| `{suite}` | `mpc`"))
        assert f"| {mpc:.3f} |" in row and f"| {ratio:.3f} (`{best}`) |" in row
        if suite in ("standard", "robust"):
            assert f"{ratio:.3f} ({mpc:.3f})" in summary
        assert ratio > 1.0  # the oracle is above every decentralised law on each suite's overall score


def test_a_ceiling_without_its_provenance_is_refused(monkeypatch):
    suites = {"quick": {"command": "quadform references --ceiling --suites quick", "machine": "m", "policies": {}}}
    with pytest.raises(generator.GenerateError, match="ceiling of suite 'quick' has no date"):
        generator._ceiling_provenance(suites)


def test_each_searched_recipe_is_what_its_search_decided():
    """For every recipe search on the docs' table whose learner reads a recipe file (PPO,
    MAPPO, IPPO, RLlib PPO) or defaults (episodic PPO), the recipe shipped now is the trial the
    table says the search decided: the best trial where it beat the recipe's own trial by the
    margin, else the recipe's trial."""
    import json

    from training.search import RECIPE_ALGORITHMS, recipe_params

    checked = 0
    for _, _, folder in generator.RECIPE_SEARCHES:
        path = ROOT / generator._search_path(folder)
        if not path.is_file():
            continue  # a search not run yet: the docs check names its missing file
        data = json.loads(path.read_text())
        if data["options"].get("algo", "ars") not in RECIPE_ALGORITHMS:
            continue
        _, decided = generator.search_decision(data)
        assert recipe_params(data["options"]) == decided["params"], folder
        checked += 1
    assert checked >= 1
