"""The packaged vehicles, tyres and studies (package data)."""

from importlib import resources

__all__ = ["PACKAGE", "packaged_tires"]

#: the package that holds them
PACKAGE = __name__


def packaged_tires() -> list[str]:
    """The ``.tir`` files shipped with the package (a vehicle file may name them bare)."""
    return sorted(p.name for p in resources.files(PACKAGE).iterdir() if p.name.endswith(".tir"))
