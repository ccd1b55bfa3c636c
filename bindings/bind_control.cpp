// placeholder until the control bindings land
#include <pybind11/pybind11.h>
namespace pivot::bindings {
void bind_control(pybind11::module_&) {}
}  // namespace pivot::bindings
