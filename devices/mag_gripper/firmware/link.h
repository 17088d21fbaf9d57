/* The Mag-Gripper's serial line protocol: frames, CRC-8, numbers (no AVR registers: host-testable).
 *
 * A frame is one line: '$' BODY '*' CK '\n', BODY being comma-separated
 * fields, CK the CRC-8 (polynomial 0x07, initial value 0) of BODY's bytes as
 * two upper-case hex digits. docs/ch3_mag_gripper.md gives the grammar.
 */
#ifndef MAG_GRIPPER_LINK_H
#define MAG_GRIPPER_LINK_H

#include <stdint.h>

#define LINK_MAX_LINE 64   /* bytes between '$' and '\n' inclusive of the checksum */
#define LINK_MAX_FIELDS 6

uint8_t link_crc8(const char *s, uint8_t n);

/* Parse results */
enum link_status {
    LINK_OK = 0,
    LINK_ERR_FORMAT,   /* no '$', no '*', bad hex, empty fields */
    LINK_ERR_CK,       /* checksum mismatch */
    LINK_ERR_SEQ_FMT,  /* the sequence field is not a number 1..65535 */
};

struct link_frame {
    uint16_t seq;
    uint8_t nfields;           /* fields after the sequence number: the command and its arguments */
    char *field[LINK_MAX_FIELDS];
};

/* Parses `line` (NUL-terminated, without '\n'; modified in place: commas become NULs). */
enum link_status link_parse(char *line, struct link_frame *out);

/* A decimal number 0..65535 with 1..5 digits; returns 0 on success. */
uint8_t link_u16(const char *s, uint16_t *out);

#endif
