/* Host link compile-time sizes (every buffer of lib/host_link is sized here).
 * HL_MAX_PAYLOAD comes from host/marcha/data/protocol.toml through host_link_msgs.h. */
#ifndef HOST_LINK_CONFIG_H
#define HOST_LINK_CONFIG_H

#include "host_link_msgs.h"

#define HL_HEADER_SIZE 3u  /* type, seq, len */
#define HL_CRC_SIZE 2u     /* CRC-16/CCITT-FALSE, big-endian */
/* largest unstuffed frame: header + payload + CRC */
#define HL_MAX_RAW (HL_HEADER_SIZE + HL_MAX_PAYLOAD + HL_CRC_SIZE)
/* largest COBS-encoded frame without its 0x00 delimiter: one overhead byte per 254 bytes, plus one */
#define HL_MAX_ENCODED (HL_MAX_RAW + HL_MAX_RAW / 254u + 1u)
/* largest frame on the wire, delimiter included */
#define HL_MAX_WIRE (HL_MAX_ENCODED + 1u)

#endif /* HOST_LINK_CONFIG_H */
