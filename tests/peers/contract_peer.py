#!/usr/bin/env python3
"""A controller that trusts bus-schema/README.md alone for its environment.

It reads the README's "External processes" table (the rows between the generated markers),
and before anything else checks that every variable the table documents for its role is set
and not empty; a missing one ends it with exit status 3 and one line naming the variables.
Then it flies the example LQR law (examples/python_lqr/controller.py, with the arguments
given here). The suite flies it as the primary and as the hot standby.
"""

import os
import re
import runpy
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "bus-schema" / "README.md"


def documented():
    """(name, set for) of every row of the README's variable table."""
    text = README.read_text(encoding="utf-8")
    begin = text.index("<!-- BEGIN GENERATED ENV")
    end = text.index("<!-- END GENERATED -->", begin)
    rows = []
    for line in text[begin:end].splitlines():
        m = re.match(r"\| `(GHV_[A-Z_]+)` \| ([a-z ]+) \|", line)
        if m:
            rows.append((m.group(1), m.group(2)))
    if not rows:
        sys.exit(f"error: {README}: no variable table found")
    return rows


def main():
    role = os.environ.get("GHV_ROLE", "")
    wanted = {"every process", "controllers"} if role == "controller" else {"every process"}
    missing = [n for n, who in documented() if who in wanted and not os.environ.get(n)]
    if missing:
        print(f"error: documented variables not set: {', '.join(missing)}", file=sys.stderr,
              flush=True)
        sys.exit(3)
    print(f"contract peer: every documented variable of a {role} "
          f"({os.environ.get('GHV_SLOT', '-')} slot) is set", flush=True)
    law = ROOT / "examples" / "python_lqr" / "controller.py"
    sys.argv = [str(law), *sys.argv[1:]]
    runpy.run_path(str(law), run_name="__main__")


if __name__ == "__main__":
    main()
