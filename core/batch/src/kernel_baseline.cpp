// The batch kernel compiled for the x86-64-v2 baseline (SSE4.2): flags in core/CMakeLists.txt.
#define ROTORBENCH_BATCH_VL 2
#define ROTORBENCH_BATCH_NS baseline
#include "kernel_impl.hpp"

namespace rb::batch {
void stepBlockBaseline(KernelArgs& a) { baseline::stepBlock(a); }
}  // namespace rb::batch
