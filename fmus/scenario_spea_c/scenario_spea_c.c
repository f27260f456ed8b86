/*
 * scenario_spea_c: the stimuli of a +SPEA (q = 3) experiment (reference phi_o_d with four time
 * derivatives, interaction torque tau_int, the fault schedule of the spring stiffnesses k_1, k_2 [N m/rad] (Figs. 8, 9))
 * as a native FMI 2.0 co-simulation FMU in C99, libc and libm only. It needs no
 * Python at run time.
 *
 * The native counterpart of the Python FMU scenario_spea (sftc_core/blocks/scenario.py):
 * the same model name, variables and model structure (scenario_spea_c_variables.h,
 * generated from it). The model is the one both scenarios share,
 * fmus/native_common/sftc_scenario.h; this FMU's own part is its fault channels
 * (FAULT_CHANNELS in scenario_spea_c_variables.h).
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sftc_fp.h" /* no contraction to FMA, whatever the build's flags */
#include "fmi2Functions.h"

#ifndef MODEL_GUID
#include "model_guid.h" /* the FMU's sources/ hold it; fmu_build/native.py passes -DMODEL_GUID instead */
#endif
#include "scenario_spea_c_variables.h"
#include "sftc_scenario.h"
