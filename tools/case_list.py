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


def table(header, array, fields):
    """Rows of `inline constexpr <Type> <array>[] = {...};` in tests/cases/<header> whose fields are
    `fields` integers followed by a `uses` expression: a list of dicts (the fields and "uses", a set of
    names), in file order. Several rows may share a line."""
    with open(os.path.join(CASES_DIR, header)) as f:
        text = f.read()
    m = re.search(r"inline constexpr \w+ " + array + r"\[\] = \{(.*?)\n\};", text, re.S)
    if not m:
        raise SystemExit(f"{array} not found in {CASES_DIR}/{header}")
    body = re.sub(r"//[^\n]*", "", m.group(1))
    row = re.compile(r"\{\s*" + r",\s*".join([r"(-?\d+)"] * len(fields)) + r",\s*([\w |]+?)\s*\}")
    out = []
    for r in row.finditer(body):
        case = {k: int(v) for k, v in zip(fields, r.groups()[:len(fields)])}
        case["uses"] = {u.strip() for u in r.group(len(fields) + 1).split("|")}
        out.append(case)
    return out


def rows(header, array, fields, use):
    """The rows of table(header, array, fields) whose uses include `use`; at least one."""
    out = [c for c in table(header, array, fields) if use in c["uses"]]
    if not out:
        raise SystemExit(f"no {use} rows in {array} of {CASES_DIR}/{header}")
    return out


def int_array(header, name):
    """The values of `inline constexpr int <name>[] = {...};` in tests/cases/<header>."""
    with open(os.path.join(CASES_DIR, header)) as f:
        m = re.search(r"inline constexpr int " + name + r"\[\] = \{([^}]*)\};", f.read())
    if not m:
        raise SystemExit(f"{name} not found in {CASES_DIR}/{header}")
    return [int(v) for v in m.group(1).split(",") if v.strip()]


if __name__ == "__main__":
    for use in ("kKernelTest", "kGradCheck", "kGolden", "kBench"):
        cases = conv_cases(use)
        print(f"{use}: {len(cases)} cases")
        for c in cases:
            print("  ", c["name"] or "-", *(c[k] for k in CONV_FIELDS))
    print("photometric golden:", rows("photometric_cases.h", "kPhotometricCases", ("N", "H", "W", "C"), "kPhotometricGolden"))
    print("pool golden:", rows("pool_cases.h", "kPoolCases", ("N", "H", "W", "C"), "kPoolGolden"),
          int_array("pool_cases.h", "kPoolGoldenWindows"))
    print("grid golden:", rows("geometry_cases.h", "kGridSampleCases", ("N", "H", "W", "C", "Ho", "Wo"), "kGridGolden"))
    print("pixel golden:", rows("geometry_cases.h", "kPixelGridCases", ("N", "H", "W"), "kPixelGolden"))
