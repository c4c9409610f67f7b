/**
 * @file
 * protocol.h - the live protocol's messages (proto/protocol.proto,
 * docs/protocol.md): frames, the version handshake, recording events and
 * controls, encoded as the original CommandMessage extended compatibly,
 * and the header of a rendered image on the reverse channel.
 *
 * Wire framing: every record is a 4-byte little-endian length, then the
 * payload. A length with bit 31 clear is a CommandMessage; bit 31 set marks
 * a rendered image (client to server): a 32-byte rf_image_header, then the
 * pixels. The 2015 original never sent a message near 2 GiB, so its framing
 * stays valid as is.
 */
#ifndef REFLECTA_PROTOCOL_H
#define REFLECTA_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/source.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

/** The live protocol's version, sent in Hello. */
#define RF_PROTOCOL_VERSION 2
/** Largest CommandMessage accepted, in bytes. */
#define RF_PROTOCOL_MAX_MESSAGE (1u << 20)
/** Bit 31 of a length word: the record is a rendered image. */
#define RF_PROTOCOL_IMAGE_BIT 0x80000000u
/** Largest image record accepted (header + pixels), in bytes. */
#define RF_PROTOCOL_MAX_IMAGE (64u << 20)
/** Bytes of an image header on the frames channel. */
#define RF_IMAGE_HEADER_SIZE 32
/** An image header's magic ("RFPX" little-endian). */
#define RF_IMAGE_MAGIC 0x58504652u /* "RFPX" little-endian */

/** What a message carries. */
typedef enum {
    RF_MSG_FRAME = 0,   /**< a frame (v2, or a 2015 KinectBody / KinectFace message) */
    RF_MSG_HELLO = 1,   /**< the handshake */
    RF_MSG_RECORD = 2,  /**< a recording event */
    RF_MSG_CONTROL = 3, /**< a control (client to server) */
    RF_MSG_OTHER = 4,   /**< a 2015 message without a frame (viseme, voice, keys) */
    RF_MSG_PLAYBACK = 5 /**< a replay's play state (server to client) */
} rf_msg_kind;

/** The type of a recording event. */
typedef enum {
    RF_RECORD_STARTED = 0,
    RF_RECORD_STOPPED = 1,
    RF_RECORD_MARK = 2,
    RF_RECORD_FAILED = 3
} rf_record_event_type;

/** The controls a client may send. */
typedef enum {
    RF_CONTROL_START = 0,
    RF_CONTROL_STOP = 1,
    RF_CONTROL_MARK = 2,
    RF_CONTROL_TOGGLE = 3,
    RF_CONTROL_PAUSE = 4,  /**< pause a replay source */
    RF_CONTROL_RESUME = 5, /**< resume a paused replay */
    RF_CONTROL_SEEK = 6    /**< a replay to rf_control.t_us */
} rf_control_type;

/** A Hello: who speaks, which protocol version, what source. */
typedef struct {
    uint32_t version;  /**< the protocol version spoken (RF_PROTOCOL_VERSION) */
    char software[64]; /**< the sender's software and version ("reflecta 0.1.0") */
    char token[128];   /**< the client's token, when it has one */
    char role[32];     /**< what the client is ("tap", "viewer") */
    char source[256];  /**< the server's source, as given to serve */
    /** The stream's metadata: joints, face channels, fps (server to client). */
    int has_meta;
    rf_take_meta meta; /**< the stream's metadata (server Hello) */
} rf_hello;

/** A recording event (started, stopped, mark, failed). */
typedef struct {
    rf_record_event_type type; /**< started, stopped, mark or failed */
    char path[256];            /**< the take's path */
    uint64_t frames;           /**< frames recorded so far */
    int64_t t_us;              /**< the event's time in the take, microseconds */
    char label[128];           /**< mark: its label */
    char text[256];            /**< failed: what went wrong */
} rf_record_event;

/** A control from a client (start, stop, toggle recording; mark). */
typedef struct {
    rf_control_type type; /**< start, stop, toggle or mark */
    char path[256];       /**< start: the take's file name ("" : the server chooses) */
    char label[128];      /**< mark: its label */
    int64_t t_us;         /**< seek: the take's time to go to, microseconds */
} rf_control;

/** One decoded (or to-be-encoded) message. Only the part named by kind is
 * meaningful; frame data goes to or comes from a separate rf_frame. */
typedef struct {
    rf_msg_kind kind;       /**< what the message is */
    uint64_t seq;           /**< frames */
    int64_t send_mono_ns;   /**< frames: CLOCK_MONOTONIC when the frame left the source */
    int legacy;             /**< decoded from a 2015 message (no v2 frame fields) */
    int legacy_type;        /**< the CommandType of an RF_MSG_OTHER message */
    int viseme;             /**< RF_MSG_OTHER, type Viseme (0): the SAPI viseme id */
    char voice_command[64]; /**< RF_MSG_OTHER, type VoiceCommand (1): the command word */
    rf_hello hello;         /**< RF_MSG_HELLO: the Hello */
    rf_record_event record; /**< RF_MSG_RECORD: the recording event */
    rf_control control;     /**< RF_MSG_CONTROL: the control */
    rf_play_state playback; /**< RF_MSG_PLAYBACK: a replay's play state (source.h) */
} rf_message;

/** Pixel formats of rendered images. */
typedef enum {
    RF_PIX_BGRA8 = 1, /**< the original's: 4 bytes a pixel, top-down */
    RF_PIX_RGBA8 = 2,
    RF_PIX_RGB8 = 3,
    RF_PIX_GRAY8 = 4
} rf_pixel_format;

/** The header of one image on the frames channel. */
typedef struct {
    uint32_t width;  /**< pixels a row */
    uint32_t height; /**< rows */
    uint16_t format; /**< rf_pixel_format */
    uint64_t seq;    /**< the client's image counter */
    int64_t t_us;    /**< the frame time the image shows, or the client's clock */
} rf_image_header;

/** Bytes a pixel of fmt, 0 for an unknown format. */
RF_EXTERN size_t rf_pixel_size(int fmt);
/** Writes the 32-byte header (magic, header size, format, width, height,
 * seq, t_us; little-endian) into out. */
RF_EXTERN void rf_image_header_pack(uint8_t out[RF_IMAGE_HEADER_SIZE], const rf_image_header *h);
/** Reads a header and checks it against the record length (header plus
 * width * height * pixel size bytes). 0 or RF_EPARSE. */
RF_EXTERN int rf_image_header_unpack(rf_image_header *out, const uint8_t *data, size_t record_len);

/** Clears msg and sets its kind. */
RF_EXTERN void rf_message_init(rf_message *msg, rf_msg_kind kind);

/**
 * Encodes msg (and, for RF_MSG_FRAME, frame with meta's joint count) as a
 * length-prefixed record. *out is malloc'd with `reserve` spare bytes in
 * front (for the caller's own header) followed by the 4-byte length and the
 * message; *len counts the prefix and the message, not the reserve. The
 * caller frees *out. Returns 0, RF_ENOMEM, or RF_ERANGE over
 * RF_PROTOCOL_MAX_MESSAGE.
 */
RF_EXTERN int rf_protocol_encode(uint8_t **out, size_t *len, size_t reserve, const rf_message *msg,
                                 const rf_frame *frame, const rf_take_meta *meta);

/**
 * Like rf_protocol_encode, into the caller's buffer of cap bytes (no
 * allocation, for a sender that recycles its buffers). Returns 0 with the
 * record's size in *len; RF_ERANGE with the size needed in *len when cap is
 * too small (nothing written, no error recorded); or the other codes.
 */
RF_EXTERN int rf_protocol_encode_into(uint8_t *buf, size_t cap, size_t *len, const rf_message *msg,
                                      const rf_frame *frame, const rf_take_meta *meta);

/**
 * Decodes one message (data without its length prefix). frame may be NULL;
 * otherwise it must be initialized (rf_frame_init) and receives a frame
 * message, at most as many joints per body as it was initialized for.
 * Returns 0 or RF_EPARSE (detail in rf_error_last).
 */
RF_EXTERN int rf_protocol_decode(rf_message *out, rf_frame *frame, const uint8_t *data, size_t len);

/** Little-endian 32-bit helpers for the framing. */
RF_EXTERN void rf_protocol_le32_put(uint8_t *p, uint32_t v);
/** The little-endian 32-bit value at p (4 bytes). */
RF_EXTERN uint32_t rf_le32_get(const uint8_t *p);

/** CLOCK_MONOTONIC in nanoseconds. */
RF_EXTERN int64_t rf_protocol_mono_ns(void);

RF_END_DECL

#endif
