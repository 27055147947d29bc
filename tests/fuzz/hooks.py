"""Schemathesis hooks for aerorom's fuzzing run in .ci/run.

An OP4 upload (`application/x-nastran-op4`) is text; the document describes it as a string,
which is sent as its UTF-8 bytes.
"""

import schemathesis


@schemathesis.serializer("application/x-nastran-op4")
def op4_serializer(ctx, value):
    if isinstance(value, bytes):
        return value
    return str(value).encode("utf-8")
