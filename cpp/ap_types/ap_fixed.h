// ap_fixed / ap_ufixed for C simulation with g++ alone (see ap_int.h; one header defines all).
#pragma once
#include "ap_int.h"
