"""The Shapeshifter flight software: the Cobots, the homebase, the launcher and ground tools."""

from fsw.core.native import ensure_fresh

ensure_fresh()  # before any compiled module can be imported
