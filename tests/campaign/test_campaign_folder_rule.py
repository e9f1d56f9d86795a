"""The folder rule over every entry of a campaign's folder: a file or a folder (empty or not) the
manifest does not list, anywhere in it, is the user's: the folder is refused with one line and
nothing in it is removed (``mkdir out/mywork`` and a rerun used to remove ``mywork``; ``mkdir -p
u/sub`` was accepted and ``sub`` removed; a user's ``.symfall-tmp-mythesis.tex.tmp`` was
deleted)."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

from _campaign_folders import KEYS, campaign_folder, write_sequence
from symfall.campaign.folder import CampaignFolder
from symfall.cli import main
from symfall.errors import SymfallError


def _tree(root: Path) -> dict:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath, name)
            rel = str(p.relative_to(root))
            out[rel] = (os.readlink(p) if p.is_symlink() else "dir" if p.is_dir()
                        else p.read_bytes() if p.is_file() else "special")
    return out


def _fifo(p: Path) -> None:
    os.mkfifo(p)


def _socket(p: Path) -> None:
    s = socket.socket(socket.AF_UNIX)
    try:
        s.bind(str(p))
    finally:
        s.close()


#: What a user may have put into a campaign's folder: (where, how).
ENTRIES = {
    "an empty folder": ("mywork", Path.mkdir),
    "an empty folder in figures/": ("figures/mywork", Path.mkdir),
    "an empty folder in models/": ("models/mywork", Path.mkdir),
    "an empty folder in runs/": ("runs/mywork", Path.mkdir),
    "nested empty folders": ("a/b/c", lambda p: p.mkdir(parents=True)),
    "a file": ("notes.txt", lambda p: p.write_text("mine\n")),
    "a file in runs/": ("runs/notes.txt", lambda p: p.write_text("mine\n")),
    "a look-alike temporary": (".symfall-tmp-mythesis.tex.tmp", lambda p: p.write_text("x\n")),
    "a look-alike temporary in runs/": ("runs/.symfall-tmp-x.json.abcdef12.tmp",
                                         lambda p: p.write_text("x\n")),
    "a link to a folder": ("elsewhere", lambda p: p.symlink_to(p.parent.parent)),
    "a dangling link": ("gone", lambda p: p.symlink_to("nowhere")),
    "a FIFO": ("pipe", _fifo),
    "a socket": ("sock", _socket),
    "a record-like name": (f"runs/{'e' * 64}.json", lambda p: p.write_text("{}\n")),
}


@pytest.mark.parametrize("entry", sorted(ENTRIES))
def test_anything_of_the_users_in_a_campaign_folder_is_refused_and_kept(tmp_path, entry):
    out = campaign_folder(tmp_path / "out")
    rel, make = ENTRIES[entry]
    make(out / rel)
    before = _tree(tmp_path)
    with pytest.raises(SymfallError) as info:
        CampaignFolder(out, keys=KEYS).open()
    line = str(info.value)
    assert "\n" not in line and rel.split("/")[0] in line, line
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("entry", ["an empty folder", "a file", "nested empty folders",
                                   "a look-alike temporary"])
def test_a_new_output_holding_anything_is_refused_by_the_command(tmp_path, capsys, entry,
                                                                 monkeypatch):
    """``mkdir -p u/sub; symfall campaign s.toml -o u``: one line, exit 2, ``sub`` kept, no run
    started."""
    import symfall.sweep.driver as driver

    monkeypatch.setattr(driver, "connect", lambda *a, **k: pytest.fail("a run was started"))
    (tmp_path / "d.csv").write_text("t,v\n0,1\n0.02,2\n")
    (tmp_path / "s.toml").write_text('[[run]]\ndata = "d.csv"\n')
    u = tmp_path / "u"
    u.mkdir()
    rel, make = ENTRIES[entry]
    make(u / rel)
    before = _tree(tmp_path)
    for extra in ([], ["--dry-run"]):
        capsys.readouterr()
        assert main(["campaign", str(tmp_path / "s.toml"), "-o", str(u), "--no-progress",
                     *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("symfall: error:"), err
        assert _tree(tmp_path) == before


def test_symfall_removes_only_the_folders_it_made(tmp_path):
    """A rerun whose products have no figure any more: figures/ (symfall's, empty) goes, and a
    folder the user made (refused first, then taken away by the user) never went."""
    out = tmp_path / "out"
    write_sequence(out, range(2), figures=True)
    (out / "figures" / "mine").mkdir()
    with pytest.raises(SymfallError, match="figures/mine/"):
        write_sequence(out, range(2), figures=False)
    assert (out / "figures" / "mine").is_dir()
    (out / "figures" / "mine").rmdir()
    write_sequence(out, range(2), figures=False)
    assert not (out / "figures").exists() and (out / "runs").is_dir()


@pytest.mark.parametrize("link", ["dangling", "loop"])
def test_a_link_to_no_folder_is_refused_before_any_run(tmp_path, capsys, link, monkeypatch):
    """A campaign's folder grows where it is: a link to nowhere (or a loop) would be made into
    a folder elsewhere, after every run; it is refused at once."""
    import symfall.sweep.driver as driver

    monkeypatch.setattr(driver, "connect", lambda *a, **k: pytest.fail("a run was started"))
    (tmp_path / "d.csv").write_text("t,v\n0,1\n0.02,2\n")
    (tmp_path / "s.toml").write_text('[[run]]\ndata = "d.csv"\n')
    out = tmp_path / "out"
    out.symlink_to("nowhere" if link == "dangling" else "out")
    assert main(["campaign", str(tmp_path / "s.toml"), "-o", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot write -o" in err[0], err
    assert out.is_symlink() and not (tmp_path / "nowhere").exists()
