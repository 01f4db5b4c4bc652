"""Security review as a test (issue 15 §4): the source is read as Python syntax trees and
searched for unsafe loaders, code execution on input, shells, listeners beyond loopback by
default and secrets handed to a log call. A finding names the file and line."""

from __future__ import annotations

import ast
import dataclasses
from collections.abc import Iterator
from pathlib import Path

import emfall
from emfall.config import EmfallConfig

SRC = Path(emfall.__file__).parent
LOOPBACK = {"127.0.0.1", "localhost", "::1"}
SECRET_WORDS = ("password", "token", "secret", "api_key", "apikey")
LOG_METHODS = {"debug", "info", "warning", "warn", "error", "exception", "critical", "log"}


def _trees() -> Iterator[tuple[str, ast.Module]]:
    for path in sorted(SRC.rglob("*.py")):
        yield path.relative_to(SRC.parent).as_posix(), ast.parse(path.read_text(), str(path))


def _name(node: ast.AST) -> str:
    """``a.b.c`` for a dotted name, else ''."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _name(node.value)
        return f"{base}.{node.attr}" if base else node.attr
    return ""


def _keyword(call: ast.Call, name: str) -> ast.expr | None:
    return next((k.value for k in call.keywords if k.arg == name), None)


def _is_const(node: ast.expr | None, value: object) -> bool:
    return isinstance(node, ast.Constant) and node.value == value


def _findings() -> list[str]:
    out: list[str] = []
    for where, tree in _trees():
        for node in ast.walk(tree):
            line = f"{where}:{getattr(node, 'lineno', 0)}"
            if isinstance(node, ast.Import | ast.ImportFrom):
                modules = (
                    [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
                )
                for module in modules:
                    if (module or "").split(".")[0] in {"pickle", "cPickle", "dill", "shelve"}:
                        out.append(f"{line}: imports {module} (unpickling runs code)")
            if not isinstance(node, ast.Call):
                continue
            func = _name(node.func)
            if func in {"eval", "exec", "compile", "__import__"}:
                out.append(f"{line}: {func}() runs code")
            if func in {"os.system", "os.popen"}:
                out.append(f"{line}: {func}() runs a shell")
            if _is_const(_keyword(node, "shell"), True):
                out.append(f"{line}: shell=True")
            if func.endswith("torch.load") and not _is_const(_keyword(node, "weights_only"), True):
                out.append(f"{line}: torch.load without weights_only=True")
            if func in {"np.load", "numpy.load"} and not _is_const(
                _keyword(node, "allow_pickle"), False
            ):
                out.append(f"{line}: np.load without allow_pickle=False")
            if func.endswith("yaml.load") and "Safe" not in ast.unparse(node):
                out.append(f"{line}: yaml.load without SafeLoader")
            if func.split(".")[-1] in LOG_METHODS and func.split(".")[0] in {
                "log",
                "logger",
                "logging",
                "LOG",
            }:
                for arg in node.args[1:]:
                    text = ast.unparse(arg).lower()
                    if any(word in text for word in SECRET_WORDS):
                        out.append(f"{line}: a log call is given {ast.unparse(arg)!r}")
    return out


def test_no_unsafe_loaders_code_execution_shells_or_logged_secrets() -> None:
    assert _findings() == []


def _host_fields(config: object, prefix: str = "") -> Iterator[tuple[str, object]]:
    for field in dataclasses.fields(config):  # type: ignore[arg-type]
        value = getattr(config, field.name)
        if dataclasses.is_dataclass(value):
            yield from _host_fields(value, f"{prefix}{field.name}.")
        elif field.name == "host" or field.name.endswith(("_host", "_bind", "_listen")):
            yield f"{prefix}{field.name}", value


def test_every_listener_defaults_to_loopback() -> None:
    hosts = dict(_host_fields(EmfallConfig()))
    assert hosts, "the config names its listeners' hosts"
    assert {k: v for k, v in hosts.items() if v not in LOOPBACK} == {}
    # and every function taking a host defaults to loopback (or has no default)
    bad = []
    for where, tree in _trees():
        for node in ast.walk(tree):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            args = node.args
            positional = args.posonlyargs + args.args
            with_default = positional[len(positional) - len(args.defaults) :]
            pairs = list(zip(with_default, args.defaults, strict=True))
            pairs += [(a, d) for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True) if d]
            for arg, default in pairs:
                if arg.arg in {"host", "bind", "bind_host", "listen_host"} and not (
                    isinstance(default, ast.Constant) and default.value in LOOPBACK
                ):
                    bad.append(f"{where}:{node.lineno}: {node.name}({arg.arg}=...)")
    assert bad == []


def test_the_checks_find_what_they_look_for(tmp_path: Path) -> None:
    # the review must be able to fail: run its rules over a file full of findings
    sample = (
        "import pickle\nimport subprocess, numpy as np, torch, yaml, logging\n"
        "log = logging.getLogger()\n"
        "eval(user_text)\nsubprocess.run(cmd, shell=True)\ntorch.load(path)\n"
        "np.load(path)\nyaml.load(text)\nlog.info('user %s', password)\n"
    )
    global SRC
    saved = SRC
    (tmp_path / "emfall").mkdir()
    (tmp_path / "emfall" / "bad.py").write_text(sample)
    SRC = tmp_path / "emfall"
    try:
        found = _findings()
    finally:
        SRC = saved
    kinds = ["pickle", "eval", "shell=True", "torch.load", "np.load", "yaml.load", "log call"]
    assert all(any(k in f for f in found) for k in kinds), found
