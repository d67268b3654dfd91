"""Reads the case lists of tests/cases/*.h, so the Python oracle and benchmark scripts use the same
cases as the C++ tests and benchmarks. No torch needed:  python3 tools/case_list.py  prints them."""
import os
import re

CASES_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "cases")
_CONV_ROW = re.compile(r'^\s*\{"([^"]*)",\s*' + r",\s*".join([r"(-?\d+)"] * 10) + r",\s*([\w |]+)\},")
CONV_FIELDS = ("N", "H", "W", "Cin", "Cout", "KH", "KW", "stride", "pad", "groups")


def conv_cases(use):
    """The cases of tests/cases/conv_cases.h whose use includes `use` ("kGolden", "kBench", ...):
    a list of dicts with "name", the ConvCase fields and "uses", in file order."""
    out = []
    with open(os.path.join(CASES_DIR, "conv_cases.h")) as f:
        for line in f:
            m = _CONV_ROW.match(line)
            if not m:
                continue
            uses = {u.strip() for u in m.group(12).split("|")}
            if use in uses:
                case = {"name": m.group(1), "uses": uses}
                case.update({k: int(v) for k, v in zip(CONV_FIELDS, m.groups()[1:11])})
                out.append(case)
    if not out:
        raise SystemExit(f"no {use} cases found in {CASES_DIR}/conv_cases.h")
    return out


if __name__ == "__main__":
    for use in ("kKernelTest", "kGradCheck", "kGolden", "kBench"):
        cases = conv_cases(use)
        print(f"{use}: {len(cases)} cases")
        for c in cases:
            print("  ", c["name"] or "-", *(c[k] for k in CONV_FIELDS))
