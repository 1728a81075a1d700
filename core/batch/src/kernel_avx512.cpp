// The batch kernel compiled for the x86-64-v4 level (AVX-512): flags in core/CMakeLists.txt.
#define ROTORBENCH_BATCH_VL 8
#define ROTORBENCH_BATCH_NS avx512
#include "kernel_impl.hpp"

namespace rb::batch {
void stepBlockAvx512(KernelArgs& a) { avx512::stepBlock(a); }
}  // namespace rb::batch
