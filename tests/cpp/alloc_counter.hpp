#pragma once
// Counts every global operator new in this test executable (Eigen's malloc guard only sees
// Eigen's own allocations). Include in exactly one translation unit per test executable.
#include <atomic>
#include <cstdlib>
#include <new>

namespace pivot::test {
inline std::atomic<long> g_allocations{0};

/// Counts allocations made between its construction and count().
class AllocationCounter {
 public:
  AllocationCounter() : start_(g_allocations.load()) {}
  long count() const { return g_allocations.load() - start_; }

 private:
  long start_;
};
}  // namespace pivot::test

void* operator new(std::size_t size) {
  pivot::test::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
