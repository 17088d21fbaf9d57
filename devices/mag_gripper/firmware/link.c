/* Frame parsing and the CRC-8 of the Mag-Gripper's serial protocol (see link.h). */
#include "link.h"

#include <string.h>

uint8_t link_crc8(const char *s, uint8_t n)
{
    /* CRC-8/SMBUS (poly 0x07): unlike NMEA's XOR it catches swapped bytes and paired bit flips */
    uint8_t crc = 0;
    for (uint8_t i = 0; i < n; i++) {
        crc ^= (uint8_t)s[i];
        for (uint8_t b = 0; b < 8; b++)
            crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ 0x07) : (uint8_t)(crc << 1);
    }
    return crc;
}

static int8_t hexval(char c)
{
    if (c >= '0' && c <= '9') return (int8_t)(c - '0');
    if (c >= 'A' && c <= 'F') return (int8_t)(c - 'A' + 10);
    return -1; /* lower case refused: one spelling per frame */
}

uint8_t link_u16(const char *s, uint16_t *out)
{
    uint32_t v = 0;
    uint8_t n = 0;
    if (!s || !*s) return 1;
    for (; *s; s++, n++) {
        if (*s < '0' || *s > '9' || n >= 5) return 1;
        v = v * 10u + (uint32_t)(*s - '0');
    }
    if (v > 65535u) return 1;
    *out = (uint16_t)v;
    return 0;
}

enum link_status link_parse(char *line, struct link_frame *out)
{
    uint8_t len = (uint8_t)strnlen(line, LINK_MAX_LINE + 1);
    if (len < 5 || len > LINK_MAX_LINE || line[0] != '$') return LINK_ERR_FORMAT;
    if (line[len - 1] == '\r') len--;  /* a terminal's CR LF */
    if (len < 5 || line[len - 3] != '*') return LINK_ERR_FORMAT;
    int8_t hi = hexval(line[len - 2]), lo = hexval(line[len - 1]);
    if (hi < 0 || lo < 0) return LINK_ERR_FORMAT;
    char *body = line + 1;
    uint8_t nbody = (uint8_t)(len - 4);
    for (uint8_t i = 0; i < nbody; i++)
        if (body[i] < 0x20 || body[i] > 0x7e || body[i] == '$' || body[i] == '*') return LINK_ERR_FORMAT;
    if (link_crc8(body, nbody) != (uint8_t)((hi << 4) | lo)) return LINK_ERR_CK;
    body[nbody] = '\0';
    /* split: seq, CMD, args */
    char *fields[LINK_MAX_FIELDS + 1];
    uint8_t nf = 0;
    char *p = body;
    fields[nf++] = p;
    for (; *p; p++) {
        if (*p == ',') {
            if (nf > LINK_MAX_FIELDS) return LINK_ERR_FORMAT;
            *p = '\0';
            fields[nf++] = p + 1;
        }
    }
    for (uint8_t i = 0; i < nf; i++)
        if (!*fields[i]) return LINK_ERR_FORMAT;
    uint16_t seq;
    if (link_u16(fields[0], &seq) || seq == 0) return LINK_ERR_SEQ_FMT;
    if (nf < 2) return LINK_ERR_FORMAT;
    out->seq = seq;
    out->nfields = (uint8_t)(nf - 1);
    for (uint8_t i = 1; i < nf; i++) out->field[i - 1] = fields[i];
    return LINK_OK;
}
