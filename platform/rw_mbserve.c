/* rw_mbserve.c - one Modbus request from framing to answer (rw_mbserve.h). */
#include "rw_mbserve.h"

void rw_mbserve_one(modbus_t *ctx, int tcp, modbus_mapping_t *map, const uint8_t *req, int len,
                    const rw_mbserve_ctx *c, rw_mbserve_result *out)
{
    int hl = modbus_get_header_length(ctx);
    int crc = tcp ? 0 : 2;
    int slave = hl >= 1 ? req[hl - 1] : 0;
    out->pdu_off = hl;
    out->pdu_len = len - hl - crc;
    out->broadcast = !tcp && slave == MODBUS_BROADCAST_ADDRESS;
    out->ex = rw_regmap_check(req + hl, out->pdu_len, c->max_alerts, c->heat_w, c->heat_h,
                              c->limits, &out->r);
    if (out->ex == RW_MB_NO_REPLY) /* not a request: a bad frame, not answered */
        return;
    if (out->ex != RW_MB_EX_NONE) {
        if (!out->broadcast)
            modbus_reply_exception(ctx, req, (unsigned)out->ex);
        return;
    }
    if (out->r.write) /* validated whole: apply */
        for (int i = 0; i < out->r.nb; i++)
            map->tab_registers[out->r.addr + i] = out->r.values[i];
    if (!out->broadcast) {
        if (c->before_reply)
            c->before_reply(c->arg);
        modbus_reply(ctx, req, len, map);
    }
}
