#pragma once
// The allocator's hold on freed memory. glibc's malloc keeps what a thread frees in that thread's
// arena for reuse, so a burst of large answers or plans (a 100 000-sample trajectory is about
// 50 MB decoded, more as text) leaves the process large long after (API.md "Limits"). The server
// bounds the arenas at its start and hands freed memory back after each large piece of work.

#include <cstddef>

namespace cast::server {

/// At most `arenas` malloc arenas for the whole process (glibc's M_ARENA_MAX; by default it is 8
/// per core). Call once, at the start, before threads are made.
void limitAllocatorArenas(int arenas);
/// The server's bound.
inline constexpr int kAllocatorArenas = 2;

/// Work this large (bytes written, stored or decoded) is followed by releaseFreedMemory().
inline constexpr std::size_t kLargeWorkBytes = std::size_t{8} << 20;

/// Returns the free memory of every arena to the system (malloc_trim); a few milliseconds.
void releaseFreedMemory();

}  // namespace cast::server
