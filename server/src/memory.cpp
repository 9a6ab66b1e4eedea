#include "memory.hpp"

#include <malloc.h>

namespace cast::server {

void limitAllocatorArenas(int arenas) {
  mallopt(M_ARENA_MAX, arenas);
}

void releaseFreedMemory() {
  malloc_trim(0);
}

}  // namespace cast::server
