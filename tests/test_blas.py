from lipphys.core.blas import KERNELS, cpu_flags, pin_blas_kernels

X86 = {"fpu", "sse2", "avx", "avx2", "fma", "avx512f"}


def test_the_kernels_are_named_where_the_cpu_runs_them_and_none_was_named():
    env = {}
    assert pin_blas_kernels(env, X86, "x86_64") == KERNELS
    assert env == {"OPENBLAS_CORETYPE": KERNELS}
    mine = {"OPENBLAS_CORETYPE": "SkylakeX"}
    assert pin_blas_kernels(mine, X86, "x86_64") == "SkylakeX"
    assert mine == {"OPENBLAS_CORETYPE": "SkylakeX"}
    for flags, machine in ((X86 - {"avx2"}, "x86_64"), (X86 - {"fma"}, "x86_64"),
                           ({"fp", "asimd"}, "aarch64")):
        env = {}
        assert pin_blas_kernels(env, flags, machine) is None and env == {}


def test_cpu_flags_are_read_from_the_first_cpu(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nflags\t\t: fpu avx2 fma\n\nprocessor\t: 1\n"
                    "flags\t\t: fpu\n")
    assert cpu_flags(info) == {"fpu", "avx2", "fma"}
    assert cpu_flags(tmp_path / "missing") == set()
