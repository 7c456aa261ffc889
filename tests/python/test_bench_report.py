"""docs/BENCHMARKS.md names the machine behind its figures (issue 9): the CPU model and the instruction-set flags
numerical results could hinge on."""
from ricochet.bench.report import cpu_line


def test_the_cpu_line_names_the_model_and_the_flags_of_note(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse4_2 avx avx2 fma\n\n"
                    "processor\t: 1\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse4_2 avx avx2 fma\n")
    line = cpu_line(info)
    assert line.startswith("CPU: AMD EPYC (2 logical CPUs)")
    assert "present: sse4_2, avx, avx2, fma" in line and "absent: avx512f, avx512dq, avx512vl" in line


def test_without_cpuinfo_it_still_says_what_it_can(tmp_path):
    assert cpu_line(tmp_path / "none").startswith("CPU: ")
