"""openapi-python-client 0.29's `from_dict` keeps the body in a local `d`, and a property named
`D` (the state-space feedthrough, a name the contract keeps: the matrix names are MATLAB's)
becomes a local `d` too, overwriting it: every StateSpace fails to parse. Until the generator
is fixed (reported upstream with a three-line document, see the issue note), the generated
code's body variable is renamed here; nothing in the document changes.

python work_around_d.py PACKAGE_DIR
"""

import re
import sys
from pathlib import Path

for path in Path(sys.argv[1]).rglob("models/*.py"):
    text = path.read_text()
    if "d = dict(src_dict)" not in text:
        continue
    text = text.replace("d = dict(src_dict)", "_body = dict(src_dict)")
    text = re.sub(r"\bd\.pop\(", "_body.pop(", text)
    text = re.sub(r"\.additional_properties = d\b", ".additional_properties = _body", text)
    path.write_text(text)
