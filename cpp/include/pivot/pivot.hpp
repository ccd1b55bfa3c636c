#pragma once
// pivotcpp's umbrella header: everything of pivot::core.

#include "pivot/control/impedance.hpp"
#include "pivot/graph/gait_graph.hpp"
#include "pivot/graph/walker.hpp"
#include "pivot/model/polyhedron.hpp"
#include "pivot/model/rotation.hpp"
#include "pivot/mpc/closed_loop.hpp"
#include "pivot/mpc/pivot_mpc.hpp"
#include "pivot/qp/dense_qp.hpp"
#include "pivot/runtime/controller.hpp"
#include "pivot/version.hpp"
