// marcha Teensy 3.1 application (minimal for now): prints the robot model's standing pose and
// centre of mass over USB serial once a second, computed with the same fixed-point lib/ code
// that the native tests check against the Python reference.
#include <Arduino.h>

#include "robot_model.h"

static void print_vec_mm(const char *name, const vec3_um_t &v)
{
    Serial.printf("%s (%ld.%03ld, %ld.%03ld, %ld.%03ld) mm\n", name, (long)(v.x / 1000), (long)abs(v.x % 1000),
                  (long)(v.y / 1000), (long)abs(v.y % 1000), (long)(v.z / 1000), (long)abs(v.z % 1000));
}

void setup()
{
    Serial.begin(115200);
}

void loop()
{
    static const uint32_t zero[MODEL_JOINTS] = { 0, 0, 0, 0, 0 };
    const vec3_um_t hip = { 0, 0, 222760 };  // standing: soles on the floor
    model_pose_t pose;
    uint32_t t0 = micros();
    model_pose(zero, zero, &hip, &pose);
    uint32_t dt = micros() - t0;
    Serial.println("marcha: standing pose");
    print_vec_mm("  right sole", pose.sole[MODEL_RIGHT]);
    print_vec_mm("  left sole ", pose.sole[MODEL_LEFT]);
    print_vec_mm("  CoM       ", pose.com);
    Serial.printf("  model_pose took %lu us\n", (unsigned long)dt);
    delay(1000);
}
