"""Read-only views of a scenario's values: a table is a ``ReadOnly`` mapping and an array a tuple,
so that changing a copy fails loudly instead of leaving the run unchanged; a scenario is changed
with ``sc["follower.k_f_mps"] = 0.3``."""

from __future__ import annotations

from typing import Any, Dict, Iterator, Mapping


def freeze(value: Any, key: str) -> Any:
    """``value`` (read from the scenario at dotted ``key``) with its tables and arrays read-only."""
    if isinstance(value, dict):
        return ReadOnly({k: freeze(v, f"{key}.{k}") for k, v in value.items()}, key)
    if isinstance(value, list):
        return tuple(freeze(v, f"{key}.{i}") for i, v in enumerate(value))
    return value


class ReadOnly(Mapping[str, Any]):
    """A table of a scenario, read-only: assigning to it raises ``TypeError`` naming the
    ``sc[key] = value`` that sets it."""

    def __init__(self, data: Dict[str, Any], key: str) -> None:
        self._data = data
        self._key = key

    def __getitem__(self, name: str) -> Any:
        return self._data[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __setitem__(self, name: str, value: Any) -> None:
        raise TypeError(
            f"`{self._key}` is a read-only view of the scenario, not a copy to edit; "
            f"set the value with sc[{self._key + '.' + name!r}] = {value!r}"
        )

    def __delitem__(self, name: str) -> None:
        raise TypeError(f"`{self._key}` is a read-only view of the scenario; keys cannot be removed")

    def to_dict(self) -> Dict[str, Any]:
        """A plain, editable copy (editing it does not change the scenario)."""
        return {k: (v.to_dict() if isinstance(v, ReadOnly) else v) for k, v in self._data.items()}

    def __repr__(self) -> str:
        return f"ReadOnly({self._key!r}, {self._data!r})"
