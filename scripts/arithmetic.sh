# Sourced by the scripts that produce or check documented numbers. OpenBLAS chooses its
# kernels by CPU model, and their last bits decide some of the uncertainty-aware
# planners' episodes (docs/reproducibility.md). On any x86-64
# CPU with AVX2 the Haswell kernels give the bits the documented tables were made with;
# set OPENBLAS_CORETYPE yourself to choose other kernels.
if [ -z "${OPENBLAS_CORETYPE:-}" ] && grep -qw avx2 /proc/cpuinfo 2>/dev/null; then
  export OPENBLAS_CORETYPE=Haswell
fi
