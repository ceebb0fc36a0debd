"""Print the README's two commands, one a line: the ```bash blocks of "## The two commands".

Used by ``.ci/run`` (which runs them verbatim) and by ``tests/test_ci.py``.
"""

import re
import sys


def commands(text: str) -> list[str]:
    match = re.search(r"^## The two commands\s*$(.*?)(?=^## |\Z)", text, flags=re.M | re.S)
    if not match:
        return []
    blocks = re.findall(r"^```bash\s*$(.*?)^```\s*$", match.group(1), flags=re.M | re.S)
    out = []
    for block in blocks:
        lines = [ln.strip() for ln in block.strip().splitlines() if ln.strip() and not ln.strip().startswith("#")]
        out.append(" ".join(lines))
    return out


if __name__ == "__main__":
    with open(sys.argv[1] if len(sys.argv) > 1 else "README.md", encoding="utf-8") as fh:
        for cmd in commands(fh.read()):
            print(cmd)
