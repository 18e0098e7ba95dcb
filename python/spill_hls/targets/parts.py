"""FPGA parts spill-hls knows (the converter and the estimator): resource totals and the DSP/memory
primitives of their family.

Totals are the public figures of each vendor's product table (AMD/Xilinx Alveo U50 and U250 data
sheets DS965 / DS962, the UltraScale+ and 7-series product selection guides; Intel Arria 10
product table) or, where named, the totals a public Quartus report gives for the part. Block RAM
is counted in the family's native block: BRAM18K (half a BRAM36) for Xilinx, M20K for Intel.
Intel logic is counted in ALMs; an Intel part's registers are 4 per ALM (each ALM has four; the
handbooks), a derived total.
"""

from __future__ import annotations

import re
import reprlib
from dataclasses import dataclass, replace

from spill_hls.errors import SpillHlsError


@dataclass(frozen=True)
class Family:
    """The arithmetic and memory primitives a family offers."""

    name: str
    vendor: str  # "xilinx" | "intel"
    dsp_name: str
    dsp_a: int  # signed multiplier operand widths of one DSP (a x b)
    dsp_b: int
    dsp_pair: tuple[int, int] | None  # two independent products per block of this size (Intel 18x19)
    bram_name: str
    bram_configs: tuple[tuple[int, int], ...]  # (depth, width) aspect ratios of one block
    lut_name: str
    luts_per_logic_unit: float  # LUT6-equivalents per counted logic unit (1 LUT, or 1 ALM ~ 2)


#: A Xilinx BRAM18K's shapes (depth, width) in both families.
XILINX_BRAM18K = ((16384, 1), (8192, 2), (4096, 4), (2048, 9), (1024, 18), (512, 36))
ULTRASCALE_PLUS = Family(
    "UltraScale+",
    "xilinx",
    "DSP48E2",
    27,
    18,
    None,
    "BRAM18K",
    XILINX_BRAM18K,
    "LUT",
    1.0,
)
SERIES7 = Family(
    "7-series",
    "xilinx",
    "DSP48E1",
    25,
    18,
    None,
    "BRAM18K",
    XILINX_BRAM18K,
    "LUT",
    1.0,
)
ARRIA10 = Family(
    "Arria 10",
    "intel",
    "DSP block",
    27,
    27,
    (18, 19),
    "M20K",
    ((16384, 1), (8192, 2), (4096, 5), (2048, 10), (1024, 20), (512, 40)),
    "ALM",
    2.0,
)


#: Agilex 7's DSP block and M20K offer what the estimator counts of Arria 10's (two 18x19 or one
#: 27x27 multiplier per block; its 9x9 modes are not used).
AGILEX7 = replace(ARRIA10, name="Agilex 7")


@dataclass(frozen=True)
class Part:
    name: str  # the canonical full part name
    prefix: str  # the device name a user's part string starts with (lower case)
    family: Family
    dsp: int
    lut: int  # LUTs (Xilinx) or ALMs (Intel)
    ff: int
    bram: int  # BRAM18K (Xilinx) or M20K (Intel)
    source: str


_XU = "AMD/Xilinx product table"
PARTS: tuple[Part, ...] = (
    Part(
        "xcu50-fsvh2104-2-e",
        "xcu50",
        ULTRASCALE_PLUS,
        5952,
        871_680,
        1_743_360,
        2688,
        f"{_XU} (Alveo U50, DS965)",
    ),
    Part(
        "xcu250-figd2104-2L-e",
        "xcu250",
        ULTRASCALE_PLUS,
        12_288,
        1_728_000,
        3_456_000,
        5376,
        f"{_XU} (Alveo U250, DS962)",
    ),
    Part(
        "xczu9eg-ffvb1156-2-e",
        "xczu9eg",
        ULTRASCALE_PLUS,
        2520,
        274_080,
        548_160,
        1824,
        f"{_XU} (Zynq UltraScale+ MPSoC)",
    ),
    Part(
        "xcvu9p-flga2104-2L-e",
        "xcvu9p",
        ULTRASCALE_PLUS,
        6840,
        1_182_240,
        2_364_480,
        4320,
        f"{_XU} (Virtex UltraScale+)",
    ),
    Part("xc7z020clg400-1", "xc7z020", SERIES7, 220, 53_200, 106_400, 280, f"{_XU} (Zynq-7000)"),
    Part(
        "10AX115S2F45I1SG",
        "10ax115",
        ARRIA10,
        1518,
        427_200,
        1_708_800,
        2713,
        "Intel product table (Arria 10 GX 1150)",
    ),
    Part(
        "10AS066N3F40E2SG",
        "10as066",
        ARRIA10,
        1687,
        251_680,
        4 * 251_680,
        2131,
        "Arria 10 SX 660, the Arria 10 SoC development kit's part: 251,680 ALMs, 1,687 DSP blocks "
        "and 2,131 M20K are the totals of a public Quartus 17.1 fit report for 10AS066N3F40E2SG; "
        "1,687 DSP blocks (3,374 18x19 multipliers) also in Intel's Arria 10 handbook",
    ),
    Part(
        "AGFB014R24B2E2V",
        "agfb014",
        AGILEX7,
        4510,
        487_200,
        4 * 487_200,
        7110,
        "Agilex 7 F-Series 014, the F-Series development kit's part: 487,200 ALMs from a public "
        "Quartus Prime Pro 25.3 report for AGFB014R24B2E2V; 4,510 DSP blocks and 7,110 M20K as "
        "quoted from Intel's product table by public code (not read in Intel's own table)",
    ),
)


#: What a part name may hold: it is pasted into build_prj.tcl and the project's README, so nothing
#: a shell, Tcl or CMake would read as syntax (every vendor part number fits this).
_PART_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")


def checked_part_name(name: object) -> str:
    """`name` stripped, if it is a plausible part number; one-line refusal otherwise."""
    text = name.strip() if isinstance(name, str) else ""
    if not _PART_NAME.fullmatch(text):
        shown = reprlib.repr(name) if isinstance(name, str) else f"a {type(name).__name__}"
        raise SpillHlsError(
            f"part name {shown} may hold only ASCII letters, digits, '-' and '_' (up to 64 characters)"
        )
    return text


def lookup_part(name: str) -> Part:
    """The part whose full part number is `name` (case-insensitive); one-line refusal otherwise.
    A prefix match took any suffix (L6: `xcu50-...-2-e-garbage` went into the Tcl, estimated as
    xcu50, and a -1 speed grade as -2): the name a project is built for is a known one, written
    as the vendor spells it (`Part.name`)."""
    key = checked_part_name(name).lower()
    for p in PARTS:
        if key == p.name.lower():
            return p
    known = ", ".join(p.name for p in PARTS)
    raise SpillHlsError(f"unknown part {reprlib.repr(name)} for the resource estimate (known: {known})")
