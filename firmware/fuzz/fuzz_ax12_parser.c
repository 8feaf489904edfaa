/* libFuzzer target: the AX-12 status packet parser (ax12_parser_feed) over an arbitrary byte
 * stream. Every packet it accepts has a valid checksum (recomputed here from the e-Manual formula),
 * at most AX12_MAX_PARAMS parameters and a non-broadcast ID. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include "ax12_packet.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static ax12_parser parser;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    ax12_parser_reset(&parser);
    for (size_t i = 0; i < size; i++) {
        ax12_status st;
        const brace_err err = ax12_parser_feed(&parser, data[i], &st);
        if (err == BRACE_OK) {
            if (st.n_params > AX12_MAX_PARAMS || st.id == AX12_BROADCAST_ID) {
                abort();
            }
            uint8_t body[AX12_MAX_PARAMS + 3u];
            body[0] = st.id;
            body[1] = (uint8_t)(st.n_params + 2u);
            body[2] = st.error;
            for (uint8_t k = 0; k < st.n_params; k++) {
                body[3u + k] = st.params[k];
            }
            unsigned sum = 0;
            for (size_t k = 0; k < (size_t)st.n_params + 3u; k++) {
                sum += body[k];
            }
            /* the packet's checksum byte is the one just fed */
            if ((uint8_t)(~sum & 0xFFu) != data[i]) {
                abort();
            }
        } else if (err != BRACE_ERR_EMPTY && err != BRACE_ERR_CHECKSUM && err != BRACE_ERR_BAD_PACKET) {
            abort();
        }
    }
    return 0;
}
