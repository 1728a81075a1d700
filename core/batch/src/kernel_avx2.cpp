// The batch kernel compiled for the x86-64-v3 level (AVX2): flags in core/CMakeLists.txt.
#define ROTORBENCH_BATCH_VL 4
#define ROTORBENCH_BATCH_NS avx2
#include "kernel_impl.hpp"

namespace rb::batch {
void stepBlockAvx2(KernelArgs& a) { avx2::stepBlock(a); }
}  // namespace rb::batch
