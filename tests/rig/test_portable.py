"""Portable protocols: no symbolic links in the repository, and every shipped protocol checks
from a clone made without them (as Git for Windows makes by default) and from a copied
protocols/ folder that has lost its rigs/."""

import shutil
import subprocess
from pathlib import Path

import pytest

from rig.files.protocol import RIG_PATH_ENV, load_protocol
from rig.files.yamlfile import FileError
from rig.planning.plan import plan

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "protocols").glob("*.yaml"))


def test_the_repository_has_no_symbolic_links():
    out = subprocess.run(["git", "ls-files", "-s"], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout
    links = [line.split("\t")[1] for line in out.splitlines() if line.startswith("120000")]
    assert not links


def test_every_rig_file_a_shipped_protocol_names_is_one_of_the_packages_defaults():
    named = {load_protocol(p).head.rig for p in SHIPPED} - {None}
    assert "rigs/harne-wang-2015.yaml" in named
    for rel in named:
        assert (ROOT / "protocols" / rel).read_bytes() == \
            (ROOT / "rig" / "defaults" / Path(rel).name).read_bytes(), rel


@pytest.mark.slow
def test_every_shipped_protocol_checks_from_a_clone_without_symlinks(tmp_path):
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", "-c", "core.symlinks=false", str(ROOT), str(clone)],
                   check=True)
    protocols = sorted((clone / "protocols").glob("*.yaml"))
    assert [p.name for p in protocols] == [p.name for p in SHIPPED]
    for path in protocols:
        proto = load_protocol(path)
        assert plan(proto, predict=False).duration_s > 0
        assert Path(proto.rig_doc.path).resolve().is_relative_to(clone.resolve())


@pytest.mark.slow
def test_a_copied_protocols_folder_finds_the_packages_rig(tmp_path):
    for p in SHIPPED:
        shutil.copy(p, tmp_path / p.name)  # no rigs/ beside them
    for path in sorted(tmp_path.glob("*.yaml")):
        proto = load_protocol(path)
        assert Path(proto.rig_doc.path).name == Path(proto.head.rig).name
        assert Path(proto.rig_doc.path).parent.name == "defaults"


def test_a_rig_folder_on_rig_path_comes_before_the_defaults(tmp_path, monkeypatch):
    mine = tmp_path / "lab-rigs"
    mine.mkdir()
    shutil.copy(ROOT / "protocols" / "rigs" / "harne-wang-2015.yaml", mine)
    shutil.copy(SHIPPED[0], tmp_path / "p.yaml")
    monkeypatch.setenv(RIG_PATH_ENV, str(mine))
    assert Path(load_protocol(tmp_path / "p.yaml").rig_doc.path).parent == mine


def test_a_missing_rig_says_where_it_looked(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(SHIPPED[0].read_text().replace("rigs/harne-wang-2015.yaml", "nope.yaml"))
    with pytest.raises(FileError, match="looked in") as err:
        load_protocol(path)
    assert f"{path}:" in str(err.value) and "rig:" in str(err.value)
