"""A reader for docs/protocol-vectors.txt: sections of `send` blocks (bytes a host writes, with their
meaning), each followed by the robot's `reply` blocks in order (`reply none`: no answer)."""

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Block:
    hex: str = ""
    means: str = ""

    @property
    def data(self) -> bytes:
        return bytes.fromhex(self.hex)


@dataclass
class Send(Block):
    label: str = ""
    replies: list = field(default_factory=list)  # [Block]; empty for `reply none`
    no_reply: bool = False


@dataclass
class Section:
    name: str
    sends: list = field(default_factory=list)

    @property
    def task(self) -> str:
        return self.name.split("-")[0]

    @property
    def role(self) -> str:
        return self.name.split("-")[1]


def load(path: Path) -> list[Section]:
    sections: list[Section] = []
    current: Block | None = None
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        if line.startswith("section "):
            sections.append(Section(line.split(None, 1)[1]))
            current = None
        elif line.startswith("send "):
            current = Send(label=line[len("send ") :])
            sections[-1].sends.append(current)
        elif line == "reply none":
            sections[-1].sends[-1].no_reply = True
            current = None
        elif line == "reply":
            current = Block()
            sections[-1].sends[-1].replies.append(current)
        elif line.startswith("  hex ") and current is not None:
            current.hex = line[len("  hex ") :]
        elif line.startswith("  means ") and current is not None:
            current.means = line[len("  means ") :]
        else:
            raise ValueError(f"{path}:{n}: cannot read {line[:60]!r}")
    return sections
