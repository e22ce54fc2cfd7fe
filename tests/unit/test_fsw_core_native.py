"""The guard of the compiled hot modules: a source edited after the build runs as Python, never
the stale extension beside it; with a fresh build the hot modules do run compiled."""

import importlib
import importlib.machinery
import json
import sys

import pytest

from fsw.core import native

EXT = importlib.machinery.EXTENSION_SUFFIXES[0]


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A package `hotpkg` with one module and, beside it, an 'extension' that is not one."""
    pkg = tmp_path / "hotpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "mod.py").write_text("VALUE = 'source'\n")
    (pkg / f"mod{EXT}").write_bytes(b"not an extension: importing it fails")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in ("hotpkg.mod", "hotpkg"):
        sys.modules.pop(name, None)


def entry(root, source="hotpkg/mod.py"):
    return {"hotpkg.mod": {"source": source, "sha256": native.digest(root / source)}}


def test_a_source_is_stale_once_edited_or_without_its_extension(package):
    modules = entry(package)
    assert native.stale(modules, package) == []
    (package / "hotpkg" / "mod.py").write_text("VALUE = 'edited'\n")
    assert native.stale(modules, package) == ["hotpkg/mod.py"]
    (package / "hotpkg" / f"mod{EXT}").unlink()
    assert native.stale(entry(package), package) == ["hotpkg/mod.py"]


def test_source_first_loads_the_source_over_the_extension_beside_it(package, monkeypatch):
    with pytest.raises(ImportError):
        importlib.import_module("hotpkg.mod")  # what Python does by itself: the extension
    sys.modules.pop("hotpkg.mod", None)
    monkeypatch.setattr(sys, "meta_path", [native.SourceFirst({"hotpkg.mod": package / "hotpkg" / "mod.py"})]
                        + sys.meta_path)
    assert importlib.import_module("hotpkg.mod").VALUE == "source"


def test_a_stale_manifest_turns_every_module_of_it_to_its_source_and_says_so(package, monkeypatch, capsys):
    manifest = package / "native.json"
    modules = entry(package)
    (package / "hotpkg" / "mod.py").write_text("VALUE = 'edited'\n")
    manifest.write_text(json.dumps({"modules": modules}))
    monkeypatch.setattr(native, "_checked", False)
    monkeypatch.setattr(sys, "meta_path", list(sys.meta_path))
    native.ensure_fresh(manifest, package)
    assert importlib.import_module("hotpkg.mod").VALUE == "edited"
    assert "hotpkg/mod.py" in capsys.readouterr().err


def test_without_a_manifest_or_extensions_nothing_changes(tmp_path, monkeypatch):
    monkeypatch.setattr(native, "_checked", False)
    monkeypatch.setattr(sys, "meta_path", list(sys.meta_path))
    before = list(sys.meta_path)
    native.ensure_fresh(tmp_path / "native.json", tmp_path)
    assert sys.meta_path == before


def test_after_a_build_the_hot_modules_run_compiled():
    if not native.MANIFEST.exists():
        pytest.skip("not built (no C compiler): the swarm runs as plain Python")
    modules = json.loads(native.MANIFEST.read_text())["modules"]
    assert native.stale(modules, native.ROOT) == []
    for name in modules:
        assert importlib.import_module(name).__file__.endswith(EXT), name


def test_extensions_without_a_manifest_are_not_used(package, monkeypatch):
    monkeypatch.setattr(native, "_checked", False)
    monkeypatch.setattr(native, "PACKAGES", ("hotpkg",))
    monkeypatch.setattr(sys, "meta_path", list(sys.meta_path))
    native.ensure_fresh(package / "native.json", package)
    assert importlib.import_module("hotpkg.mod").VALUE == "source"


def test_the_switch_runs_a_fresh_build_as_python(package, monkeypatch):
    manifest = package / "native.json"
    manifest.write_text(json.dumps({"modules": entry(package)}))
    monkeypatch.setattr(native, "_checked", False)
    monkeypatch.setattr(sys, "meta_path", list(sys.meta_path))
    monkeypatch.setenv(native.SWITCH, "0")
    native.ensure_fresh(manifest, package)
    assert importlib.import_module("hotpkg.mod").VALUE == "source"
