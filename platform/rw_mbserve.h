/* rw_mbserve.h - what the Modbus server does with one received request:
 * the framing around the PDU, the register map's rules, a valid write
 * applied, the answer sent. No threads and no state of its own, so the
 * server thread (rw_modbus.c) and the fuzz harness (fuzz/fuzz_modbus.c) run
 * the same code. */
#ifndef RW_MBSERVE_H
#define RW_MBSERVE_H

#include <stdint.h>

#include <modbus/modbus.h>

#include "rw_regmap.h"

typedef struct {
    int max_alerts, heat_w, heat_h; /* the map's geometry */
    const rw_regmap_limits *limits; /* the settings' ranges */
    /* called just before a normal answer (not for exceptions): the server
     * refreshes the input-register image there; NULL = nothing */
    void (*before_reply)(void *arg);
    void *arg;
} rw_mbserve_ctx;

typedef struct {
    int ex;        /* rw_regmap_check's result: RW_MB_NO_REPLY (not a request: a bad
                        frame, nothing sent), RW_MB_EX_NONE or an exception code */
    int broadcast; /* RTU to address 0: acted on, never answered */
    int pdu_off;   /* the PDU is req[pdu_off .. pdu_off + pdu_len) */
    int pdu_len;
    rw_regmap_req r; /* the request as decoded (r.write: applied to map->tab_registers) */
} rw_mbserve_result;

/* One request as modbus_receive framed it (req[0..len), ADU with header;
 * RTU when !tcp, with its two CRC bytes). A valid write is applied to
 * map->tab_registers before the answer; the answer (modbus_reply or
 * modbus_reply_exception on ctx) is sent unless the request is a broadcast
 * or not a request. */
void rw_mbserve_one(modbus_t *ctx, int tcp, modbus_mapping_t *map, const uint8_t *req, int len,
                    const rw_mbserve_ctx *c, rw_mbserve_result *out);

#endif
