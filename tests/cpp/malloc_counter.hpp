#pragma once
// Counts every malloc of this test executable by interposing glibc's malloc (operator new and
// Eigen's allocator both end in it). Eigen's own guard (EIGEN_RUNTIME_NO_MALLOC) is an
// eigen_assert, compiled out under NDEBUG, so the hot-path "allocates nothing" tests rely on
// this count. Include it in exactly one translation unit per test executable.
//
// Under ASan or TSan (make sanitize) the sanitizer owns malloc: an interposed malloc would hand
// out blocks its free() never saw, and would run (instrumented) before its shadow memory exists.
// There the count comes from the sanitizer's allocation hook, which sees malloc and new alike.
#include <atomic>
#include <cstddef>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PIVOT_TEST_UNDER_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define PIVOT_TEST_UNDER_SANITIZER 1
#endif
#endif

#if defined(PIVOT_TEST_UNDER_SANITIZER)
// compiler-rt's allocator hooks (both must be non-null); GCC ships no header declaring them.
extern "C" int __sanitizer_install_malloc_and_free_hooks(
    void (*malloc_hook)(const volatile void*, std::size_t),
    void (*free_hook)(const volatile void*));
namespace pivot::test {
inline std::atomic<long> g_malloc_calls{0};
inline void count_malloc(const volatile void*, std::size_t) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
}
inline void ignore_free(const volatile void*) {}
// Not inline: an unused inline variable is never initialised, and this one installs the hooks.
const bool g_malloc_hooks_installed =
    __sanitizer_install_malloc_and_free_hooks(count_malloc, ignore_free) != 0;
}  // namespace pivot::test
#define PIVOT_TEST_COUNTS_MALLOC 1
#elif defined(__GLIBC__)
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
