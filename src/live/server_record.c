/*
 * server_record.c - recording in the live loop (server.h): start with the
 * --record path or a timestamped name, stop, cancel (the file goes), marks
 * in a .marks file beside the take, and the frames written in place as they
 * come, each control and failure told to the clients as a record event.
 */
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "reflecta/error.h"

#include "server_impl.h"

void rf__server_record_event(rf_server *s, rf_record_event_type type, const char *label,
                             const char *text)
{
    rf_message m;
    rf_message_init(&m, RF_MSG_RECORD);
    m.record.type = type;
    snprintf(m.record.path, sizeof m.record.path, "%.255s", s->rec_path);
    m.record.frames = s->rec_frames;
    m.record.t_us = s->rec_started ? s->frame.t_us - s->rec_t0 : 0;
    snprintf(m.record.label, sizeof m.record.label, "%s", label ? label : "");
    snprintf(m.record.text, sizeof m.record.text, "%s", text ? text : "");
    msg_t *msg = rf__server_encode(s, &m, NULL, NULL);
    if (msg) {
        rf__server_broadcast(s, msg);
        rf__server_msg_release(msg);
    }
}

/* ================================================================
 * recording
 * ================================================================ */

int rf_server_record_start(rf_server *s, const char *path)
{
    char name[4096];
    if (s->writer)
        return rf_error_set(RF_EINVAL, s->rec_path, 0, 0, "already recording");
    if (!path && s->opt.record_path && s->st.recordings == 0) {
        path = s->opt.record_path;
    } else if (!path) {
        time_t now = time(NULL);
        struct tm tm;
        char stamp[32];
        localtime_r(&now, &tm);
        strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
        snprintf(name, sizeof name, "%s/take-%s.mocap", s->opt.record_dir ? s->opt.record_dir : ".",
                 stamp);
        path = name;
    }
    rf_take_meta meta = s->meta;
    meta.start_unix_us = (int64_t)time(NULL) * 1000000;
    rf_write_options wo;
    rf_write_options_init(&wo);
    wo.flags = RF_WRITE_IN_PLACE;
    int err = rf_writer_open(&s->writer, path, RF_FMT_UNKNOWN, &meta, &wo);
    if (err < 0) {
        rf__server_log_error(s, "cannot record");
        rf__server_record_event(s, RF_RECORD_FAILED, NULL, rf_error_last()->message);
        return err;
    }
    snprintf(s->rec_path, sizeof s->rec_path, "%s", path);
    s->rec_frames = 0;
    s->rec_started = 0;
    s->st.recordings++;
    rf__server_log(s, "recording to %s", path);
    rf__server_record_event(s, RF_RECORD_STARTED, NULL, NULL);
    return 0;
}

int rf_server_record_stop(rf_server *s)
{
    if (!s->writer)
        return 0;
    int err = rf_writer_close(s->writer);
    s->writer = NULL;
    if (s->marks) {
        fclose(s->marks);
        s->marks = NULL;
    }
    if (err < 0) {
        rf__server_log_error(s, "recording failed");
        s->rec_error = err;
        rf__server_record_event(s, RF_RECORD_FAILED, NULL, rf_error_last()->message);
        return err;
    }
    rf__server_log(s, "recorded %llu frames to %s", (unsigned long long)s->rec_frames, s->rec_path);
    rf__server_record_event(s, RF_RECORD_STOPPED, NULL, NULL);
    return 0;
}

int rf_server_record_cancel(rf_server *s)
{
    if (!s->writer)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "not recording");
    rf_writer_abort(s->writer);
    s->writer = NULL;
    if (s->marks) {
        fclose(s->marks);
        s->marks = NULL;
    }
    /* A recording writes its target in place: the file itself goes. */
    char marks[4200];
    snprintf(marks, sizeof marks, "%s.marks", s->rec_path);
    remove(marks);
    if (remove(s->rec_path) < 0 && errno != ENOENT)
        rf__server_log(s, "cannot delete %s: %s", s->rec_path, strerror(errno));
    rf__server_log(s, "cancelled the take %s (%llu frames)", s->rec_path,
                   (unsigned long long)s->rec_frames);
    rf__server_record_event(s, RF_RECORD_STOPPED, NULL, "cancelled");
    return 0;
}

int rf_server_mark(rf_server *s, const char *label)
{
    if (!s->writer)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "not recording");
    if (!s->marks) {
        char path[4200];
        snprintf(path, sizeof path, "%s.marks", s->rec_path);
        s->marks = fopen(path, "w");
        if (!s->marks)
            return rf_error_set(RF_EIO, path, 0, 0, "cannot create: %s", strerror(errno));
    }
    double t = s->rec_started ? (double)(s->frame.t_us - s->rec_t0) / 1e6 : 0.0;
    /* One line a mark, whatever a client sends as its label. */
    char clean[128];
    snprintf(clean, sizeof clean, "%s", label && *label ? label : "mark");
    for (char *p = clean; *p; p++)
        if ((unsigned char)*p < 0x20 || *p == 0x7f)
            *p = ' ';
    fprintf(s->marks, "%.6f %llu %s\n", t, (unsigned long long)s->rec_frames, clean);
    fflush(s->marks);
    rf__server_log(s, "mark at %.3f s (frame %llu) %s", t, (unsigned long long)s->rec_frames,
                   clean);
    rf__server_record_event(s, RF_RECORD_MARK, label, NULL);
    return 0;
}

void rf__server_record_frame(rf_server *s, rf_frame *f)
{
    if (!s->writer)
        return;
    if (!s->rec_started) {
        s->rec_started = 1;
        s->rec_t0 = f->t_us;
    }
    /* Recording time starts at the recording's first frame. */
    int64_t t = f->t_us, ft = f->face.t_us;
    f->t_us = t - s->rec_t0;
    f->face.t_us = ft - s->rec_t0;
    int err = rf_writer_write(s->writer, f);
    f->t_us = t;
    f->face.t_us = ft;
    if (err < 0) {
        rf__server_log_error(s, "recording write failed");
        s->rec_error = err;
        rf_writer_abort(s->writer);
        s->writer = NULL;
        rf__server_record_event(s, RF_RECORD_FAILED, NULL, rf_error_last()->message);
        return;
    }
    s->rec_frames++;
    s->st.recorded++;
}
