"""Files written safely: atomically, with the user's umask, JSON always valid.

The project's one atomic-write helper (:mod:`.atomic`) and its JSON writer
(:mod:`.json_safe`). Every module that writes a result file uses these, from the
classification package to the apps; nothing here imports the rest of the project
but ``models.limits`` (numbers only), where the size limits of the input files live.
"""

from .atomic import atomic_folder, atomic_open, save_npz, umask_mode, write_bytes, write_text
from .json_safe import dumps_json, sanitize, write_json

__all__ = ["atomic_open", "atomic_folder", "write_text", "write_bytes", "save_npz", "umask_mode",
           "sanitize", "dumps_json", "write_json"]
from .inputs import (InputFileError, check_input_file, check_npz, check_run_folder, excerpt, inside,  # noqa: E402
                     npz_headers, open_input, read_input_bytes, read_input_text)

__all__ += ["InputFileError", "check_input_file", "check_npz", "check_run_folder", "excerpt", "inside",
            "npz_headers", "open_input", "read_input_bytes", "read_input_text"]
