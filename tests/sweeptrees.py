"""Helpers for tests that build sweep configs and compare generated datasets."""
from pathlib import Path


def changed(tree: dict, changes: dict) -> dict:
    """``tree`` with each "a/b/c" key of ``changes`` set at that path (tables created)."""
    for key, value in changes.items():
        node = tree
        *parents, leaf = key.split("/")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return tree


def files_of(root: Path) -> dict[str, bytes]:
    """Every file below root by its relative path, with its bytes."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}
