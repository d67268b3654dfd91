#pragma once
// Every autograd op of the engine.
#include "engine/ops_activation.h"
#include "engine/ops_conv.h"
#include "engine/ops_elementwise.h"
#include "engine/ops_geometry.h"
#include "engine/ops_maxpool.h"
#include "engine/ops_norm.h"
#include "engine/ops_photometric.h"
#include "engine/ops_pool.h"
#include "engine/ops_reduce.h"
#include "engine/ops_shape.h"
