// placeholder until the runtime bindings land
#include <pybind11/pybind11.h>
namespace pivot::bindings {
void bind_runtime(pybind11::module_&) {}
}  // namespace pivot::bindings
