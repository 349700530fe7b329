"""The Hub stand-in (tests/conftest.py) behaves like the Hub where rtcn relies on it."""

from pathlib import Path

import pytest
from huggingface_hub.errors import RepositoryNotFoundError


def test_standin_uploads_like_the_hub(hub, tmp_path: Path) -> None:
    """Ignore patterns and the client's default ignores apply, branches and tags resolve to folders."""
    source = tmp_path / "src"
    for name in ("meta/info.json", "images/x.png", ".cache/huggingface/download/x", "data/a.parquet"):
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        (source / name).write_text(name)
    hub.create_repo("alice/x", repo_type="dataset")
    hub.upload_folder(repo_id="alice/x", folder_path=source, repo_type="dataset", ignore_patterns=["images/"])
    hub.create_tag("alice/x", tag="v3.0", repo_type="dataset")
    repo = hub.repo_dir("alice/x", "dataset")
    assert sorted(p.relative_to(repo).as_posix() for p in repo.rglob("*") if p.is_file()) == [
        "data/a.parquet",
        "meta/info.json",
    ]
    assert hub.repo_dir("alice/x", "dataset", "v3.0") == repo
    assert [tag.name for tag in hub.list_repo_refs("alice/x", repo_type="dataset").tags] == ["v3.0"]
    with pytest.raises(RepositoryNotFoundError):
        hub.list_repo_refs("alice/missing", repo_type="dataset")
