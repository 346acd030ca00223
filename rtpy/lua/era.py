"""Telling the two course eras apart from what a script does.

2005-era scripts (Lua 5.0/5.1, the manual's framework) compose transforms on the
right; 2015+ scripts (Lua 5.3) on the left. The strongest evidence is gr.mesh's
form (Lua tables vs an OBJ file name); Lua-version names (`unpack`,
`string.gfind` vs `table.unpack`) come next. Without evidence: the modern era.
"""
from ..scene.transforms import MODERN_ERA, OLD_ERA

STRONG = ("gr.mesh",)


class EraDetector:
    def __init__(self):
        self.evidence: list[tuple[str, str, str]] = []  # (era, what, where)

    def add(self, era: str, what: str, where: str) -> None:
        self.evidence.append((era, what, where))

    def decide(self) -> tuple[str, str]:
        """(era, reason) from the evidence seen so far."""
        strong = [e for e in self.evidence if e[1].startswith(STRONG)]
        for pool in (strong, self.evidence):
            if pool:
                era, what, where = pool[0]
                others = {e[0] for e in pool} - {era}
                note = f" (other evidence pointed to {', '.join(others)})" if others else ""
                return era, f"{what} at {where}{note}"
        return MODERN_ERA, "no era-specific call seen; the 2015+ order is the default"


def describe(era: str) -> str:
    return {OLD_ERA: "2005 (each transform composed on the right, M = M·T)",
            MODERN_ERA: "2015+ (each transform composed on the left, M = T·M)"}[era]
