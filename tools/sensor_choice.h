#pragma once
// The --sensor rule of render / generate lives in the orchestration library:
// tools/loop/sensor_choice.h (kept here for the includes of other modules' tests).
#include "tools/loop/sensor_choice.h"
