"""Everything that reads or writes files.

* :mod:`.design` — design files (TOML): load, validate, save;
* :mod:`.runs` — run directories written by ``dualaxis tune`` and ``dualaxis schedule``;
* :mod:`.figures` — the PNG figures of a run;
* :mod:`.jsonio` — the one JSON sanitiser (numpy -> Python, non-finite -> ``null``) and
  strict JSON text;
* :mod:`.atomic` — atomic writes: one file (temporary file + rename) and one directory
  (staged beside the target, swapped in whole).

The submodules are imported on demand (this package imports none of them), so reading
a design does not pay for matplotlib.
"""
