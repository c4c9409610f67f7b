/*
 * read_take.c - open any take libreflecta reads and print per-joint
 * statistics: how often each joint was tracked, inferred or missing, and
 * the range of its height. Built with pkg-config:
 *
 *   cc -std=c11 read_take.c $(pkg-config --cflags --libs reflecta) -o read_take
 *   ./read_take take.mocap
 */
#include <reflecta/reflecta.h>

#include <float.h>
#include <stdio.h>

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: read_take TAKE\n");
        return 2;
    }
    rf_reader *reader = NULL;
    char msg[1024];
    if (rf_reader_open(&reader, argv[1], RF_FMT_UNKNOWN) < 0) {
        fprintf(stderr, "read_take: %s\n", rf_error_format(msg, sizeof msg));
        return 1;
    }
    const rf_take_meta *meta = rf_reader_meta(reader);
    rf_frame frame;
    if (rf_frame_init(&frame, meta->joint_count) < 0) {
        rf_reader_free(reader);
        return 1;
    }
    static unsigned long long state[RF_MAX_JOINTS][3];
    static float ymin[RF_MAX_JOINTS], ymax[RF_MAX_JOINTS];
    for (size_t j = 0; j < meta->joint_count; j++) {
        ymin[j] = FLT_MAX;
        ymax[j] = -FLT_MAX;
    }
    unsigned long long frames = 0, samples = 0;
    int rc;
    while ((rc = rf_reader_next(reader, &frame)) == 1) {
        frames++;
        for (uint32_t b = 0; b < frame.body_count; b++, samples++)
            for (size_t j = 0; j < meta->joint_count; j++) {
                const rf_joint *jt = &frame.bodies[b].joints[j];
                state[j][jt->state < 3 ? jt->state : 0]++;
                if (jt->state != RF_TRACK_NOT_TRACKED) {
                    ymin[j] = jt->pos.y < ymin[j] ? jt->pos.y : ymin[j];
                    ymax[j] = jt->pos.y > ymax[j] ? jt->pos.y : ymax[j];
                }
            }
    }
    if (rc < 0)
        fprintf(stderr, "read_take: %s\n", rf_error_format(msg, sizeof msg));
    printf("%s: %s, %llu frames, %llu body samples, %zu joints (libreflecta %s)\n", argv[1],
           rf_format_name(rf_reader_format(reader)), frames, samples, meta->joint_count,
           rf_version_string());
    printf("%-16s %9s %9s %9s %8s %8s\n", "joint", "tracked", "inferred", "missing", "y min",
           "y max");
    for (size_t j = 0; j < meta->joint_count; j++) {
        int seen = ymin[j] <= ymax[j];
        printf("%-16s %9llu %9llu %9llu %8.3f %8.3f\n", meta->joint_names[j],
               state[j][RF_TRACK_TRACKED], state[j][RF_TRACK_INFERRED],
               state[j][RF_TRACK_NOT_TRACKED], seen ? ymin[j] : 0.0f, seen ? ymax[j] : 0.0f);
    }
    rf_frame_dispose(&frame);
    rf_reader_free(reader);
    return rc < 0 ? 1 : 0;
}
