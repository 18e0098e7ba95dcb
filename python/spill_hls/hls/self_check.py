"""The project's own bit-exact check: the emulator's raw action words on the project's test inputs.

`tb_data/expected_raw.txt` holds, for every tick of `tb_data/inputs.txt` (a reset at each spill's
first sample), the raw word of the action the IR computes, from the C++ emulator that `spill-hls
verify` checks against the csim. The project's CMake adds the ctest `csim_bit_exact` when the file
is there, so the generated folder checks every word itself, with g++ and CMake only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spill_hls.ir import IR

FILE = "expected_raw.txt"


def raw_words(ir: IR, intensity: np.ndarray) -> np.ndarray:
    """(spills, ticks) raw action words of `ir` on the intensity rows, each row one spill from reset
    (the compiled emulator: convert computes them, the backend only writes them)."""
    from spill_hls.verify.emulator import Emulator

    em = Emulator(ir, intensity.shape[0])
    em.reset()
    return np.stack([em.step(intensity[:, t])[1] for t in range(intensity.shape[1])], 1)


def write_expected_raw(words: np.ndarray, tb_data: Path) -> Path:
    """Write tb_data/expected_raw.txt: '# kind raw', then one word per line, spill after spill."""
    path = tb_data / FILE
    with open(path, "w") as f:
        f.write(
            "# spill-hls expected raw action words (the emulator's), one line per tick, spill after spill\n"
        )
        f.write("# kind raw\n")
        f.write("# tolerance 0\n")
        for w in words.reshape(-1):
            f.write(f"{int(w)}\n")
    return path
