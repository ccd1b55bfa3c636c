#pragma once
// Counts every malloc of this test executable by interposing glibc's malloc (operator new and
// Eigen's allocator both end in it). Eigen's own guard (EIGEN_RUNTIME_NO_MALLOC) is an
// eigen_assert, compiled out under NDEBUG, so the hot-path "allocates nothing" tests rely on
// this count. Include it in exactly one translation unit per test executable.
#include <atomic>
#include <cstddef>

#if defined(__GLIBC__)
extern "C" void* __libc_malloc(std::size_t size);
namespace pivot::test {
inline std::atomic<long> g_malloc_calls{0};  // atomic: some tests allocate from two threads
}  // namespace pivot::test
extern "C" void* malloc(std::size_t size) {
  pivot::test::g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#define PIVOT_TEST_COUNTS_MALLOC 1
#endif

namespace pivot::test {
/// mallocs since the process started (0 when not on glibc: the tests then check nothing).
inline long malloc_calls() {
#if defined(PIVOT_TEST_COUNTS_MALLOC)
  return g_malloc_calls.load(std::memory_order_relaxed);
#else
  return 0;
#endif
}

/// Counts mallocs between its construction and count().
class AllocationCounter {
 public:
  AllocationCounter() : start_(malloc_calls()) {}
  long count() const { return malloc_calls() - start_; }

 private:
  long start_;
};
}  // namespace pivot::test
