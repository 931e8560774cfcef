"""The README's Python examples run as printed, so the documented API cannot drift from the code."""

import functools
import importlib
import inspect
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
EXAMPLES = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_the_readme_has_its_examples():
    assert len(EXAMPLES) >= 2  # the library example and the Gymnasium one


@pytest.mark.parametrize("code", EXAMPLES, ids=[f"example{i}" for i in range(len(EXAMPLES))])
def test_readme_example_runs(code, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # anything an example writes stays out of the checkout
    exec(compile(code, str(README), "exec"), {"__name__": "readme_example"})
    capsys.readouterr()


LIBRARY_MODULES = [
    "planner.primitives", "planner.scenario", "planner.search", "planner.traffic", "planner.plot",
    "skills.checkpoint", "skills.adapter", "skills.envs", "skills.features", "skills.mirror", "skills.priors",
    "skills.diayn", "skills.sac", "skills.train", "skills.demo", "baselines.mindisp", "baselines.lane_change",
    "evaluation.runner", "evaluation.primitive_sets", "evaluation.scenarios",
]


def _undocumented(module_name):
    """Public functions, methods and properties of ``module_name`` without a docstring (an override
    counts as documented when the method it overrides is), and functions missing type hints."""
    module = importlib.import_module(module_name)
    found = []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module_name or name == "main":
            continue
        if inspect.isfunction(obj):
            signature = inspect.signature(obj)
            if not inspect.getdoc(obj):
                found.append(name)
            if any(p.annotation is inspect.Parameter.empty for p in signature.parameters.values()):
                found.append(f"{name} (type hints)")
        elif inspect.isclass(obj):
            for attr, member in vars(obj).items():
                is_method = inspect.isfunction(getattr(member, "__func__", member)) or isinstance(member, (property, functools.cached_property))
                if not attr.startswith("_") and is_method and not inspect.getdoc(getattr(obj, attr)):
                    found.append(f"{name}.{attr}")
    return found


@pytest.mark.parametrize("module_name", LIBRARY_MODULES)
def test_the_library_api_is_documented(module_name):
    assert _undocumented(module_name) == []


PYPROJECT_SCRIPTS = (README.parent / "pyproject.toml").read_text().split("[project.scripts]\n")[1].split("\n[")[0]
SCRIPTS = dict(re.findall(r'^([\w-]+) = "([\w.]+:\w+)"$', PYPROJECT_SCRIPTS, re.M))


def test_the_readme_names_exactly_the_console_scripts_and_each_points_at_a_function():
    commands = README.read_text().split("\nCommands: ")[1].split("\n\n")[0]
    assert len(SCRIPTS) >= 10 and set(re.findall(r"`([\w-]+)`", commands)) == set(SCRIPTS)
    for name, target in SCRIPTS.items():
        module, function = target.split(":")
        assert callable(getattr(importlib.import_module(module), function, None)), name


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_each_command_calls_itself_by_its_name_under_python_m_too(name, capsys):
    """``python -m planner.bench --help`` printed ``usage: bench.py``, a name no one can run."""
    module, function = SCRIPTS[name].split(":")
    with pytest.raises(SystemExit) as exit_info:
        getattr(importlib.import_module(module), function)(["--help"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: {name} ")
