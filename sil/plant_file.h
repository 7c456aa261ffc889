/* plant_file.h: `ricochet-sil --plant FILE`, the robot the SIL simulates when it differs from the firmware's belief
 * (docs/robustness.md). JSON: robot.json's keys (what the robot truly is; a key left out keeps robot.json's value)
 * plus optional joint, motor, sensor, gripper and bus terms, each ideal when absent. Keys starting with '_' are
 * comments. A file that repeats robot.json flies bit for bit as no --plant at all. */
#ifndef RICOCHET_SIL_PLANT_FILE_H
#define RICOCHET_SIL_PLANT_FILE_H

#include <stdbool.h>
#include <stddef.h>
#include "plant.h"
#include "sil_hal.h"

/* The plant of robot.json (build/gen/robot_params.h) with ideal sensors. */
void sil_plant_defaults(sil_robot_t *r, sil_sensor_opts_t *s);

/* Reads FILE over the defaults. On false, err says which key and why, and r, s are untouched. */
bool sil_plant_file_load(const char *path, sil_robot_t *r, sil_sensor_opts_t *s, char *err, size_t n);

#endif
