"""Cross-check vectors of lib/sensor_sim (the SITL's synthetic soles) from the Python sensor models:
the FSR 402's nominal reading through the divider and ADC (marcha.model.sensors.SoleParams.counts) and
a foot's force shared by its cells (marcha.physics.soles.distribute). test/test_sensor_sim reads them."""
from __future__ import annotations

import numpy as np

from marcha.codegen.robot import HEADER_NOTE


def fsr_cases() -> list[tuple[int, int]]:
    from marcha.model.sensors import SOLES
    f = np.concatenate([[0, 50, 150, 199], np.geomspace(200, 40000, 60).round(), [57, 1000, 7422, 14844]])
    return [(int(v), int(SOLES.counts(v / 1000.0))) for v in f]


def distribute_cases(n: int = 48) -> list[tuple]:
    from marcha.model.sensors import SOLES
    from marcha.physics.soles import distribute
    rng = np.random.default_rng(23)
    out = []
    pts = [(0, 0), (50000, -30000), (-50000, 30000), (60000, 0), (0, -45000), (25000, 10000), (-40000, -25000)]
    pts += [tuple(int(v) for v in rng.uniform([-55000, -35000], [55000, 35000])) for _ in range(n)]
    for k, (x, y) in enumerate(pts):
        foot = k % 2
        force = int(rng.integers(150, 15000))
        f, _ = distribute(force / 1000.0, (x / 1000.0, y / 1000.0), SOLES.cells_mm[foot])
        out.append((foot, force, x, y, [int(round(v * 1000.0)) for v in f]))
    return out


def gen_sensor_vectors() -> str:
    fsr = ",\n".join(f"    {{ {f}, {c} }}" for f, c in fsr_cases())
    dist = ",\n".join(f"    {{ {foot}, {force}, {x}, {y}, {{ {', '.join(map(str, cells))} }} }}"
                      for foot, force, x, y, cells in distribute_cases())
    return f"""/* {HEADER_NOTE} */
/* Cross-check vectors of lib/sensor_sim from marcha.model.sensors / marcha.physics.soles
 * (host/marcha/codegen/sensor_vectors.py): the FSR 402's nominal counts at a force (mN), and a foot's
 * force (mN) at a CoP in its sole frame (um) shared by its four cells (mN, rounded). */
#ifndef SENSOR_VECTORS_H
#define SENSOR_VECTORS_H

#include <stdint.h>

typedef struct {{
    int32_t force_mn;
    uint16_t counts;
}} fsr_vector_t;

typedef struct {{
    uint8_t foot;
    int32_t force_mn, x_um, y_um;
    int32_t cell_mn[4];
}} distribute_vector_t;

static const fsr_vector_t FSR_VECTORS[] = {{
{fsr}
}};
#define FSR_VECTOR_COUNT (sizeof FSR_VECTORS / sizeof FSR_VECTORS[0])

static const distribute_vector_t DISTRIBUTE_VECTORS[] = {{
{dist}
}};
#define DISTRIBUTE_VECTOR_COUNT (sizeof DISTRIBUTE_VECTORS / sizeof DISTRIBUTE_VECTORS[0])

#endif /* SENSOR_VECTORS_H */
"""


GENERATED = {"test/vectors/sensor_vectors.h": gen_sensor_vectors}
