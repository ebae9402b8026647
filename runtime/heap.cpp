#include "runtime/heap.hpp"

#include <cstddef>  // defines __GLIBC__ where the C library is glibc's
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace mxr {

void tune_heap_for_long_runs() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  mallopt(M_TRIM_THRESHOLD, 8 << 20);
#endif
}

}  // namespace mxr
