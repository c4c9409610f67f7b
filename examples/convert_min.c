/*
 * convert_min.c - read a take, filter it, solve the first body onto the
 * Mecanim rig and write a BVH: the library's whole offline path.
 *
 *   cc -std=c11 convert_min.c $(pkg-config --cflags --libs reflecta) -o convert_min
 *   ./convert_min take.csv out.bvh
 */
#include <reflecta/reflecta.h>

#include <stdio.h>

static int fail(const char *what)
{
    char msg[1024];
    fprintf(stderr, "convert_min: %s: %s\n", what, rf_error_format(msg, sizeof msg));
    return 1;
}

int main(int argc, char **argv)
{
    if (argc != 3)
        return fprintf(stderr, "usage: convert_min IN OUT.bvh\n"), 2;
    rf_take take;
    rf_chain *chain = NULL;
    rf_motion motion;
    uint64_t id;
    if (rf_take_read_file(&take, argv[1], RF_FMT_UNKNOWN) < 0)
        return fail("read");
    int ok = rf_chain_parse(&chain, "offline", &take.meta) == 0 &&
             rf_chain_apply_take(chain, &take) == 0 && rf_take_body_ids(&take, &id, 1) > 0 &&
             rf_solve_body(&motion, &take, id, "mecanim", NULL) == 0;
    rf_chain_free(chain);
    if (!ok)
        return rf_take_dispose(&take), fail("filter and solve");
    printf("body %llu: %zu samples, %zu bones, scale %.2f\n", (unsigned long long)id, motion.count,
           motion.rig.count, motion.scale);
    rf_motion_dispose(&motion);

    rf_write_options opt;
    rf_write_options_init(&opt);
    opt.rig = "mecanim";
    rf_writer *w = NULL;
    int err = rf_writer_open(&w, argv[2], RF_FMT_BVH, &take.meta, &opt);
    for (size_t i = 0; err == 0 && i < take.count; i++)
        err = rf_writer_write(w, &take.frames[i]);
    if (w)
        err = err < 0 ? (rf_writer_abort(w), err) : rf_writer_close(w);
    rf_take_dispose(&take);
    return err < 0 ? fail("write") : 0;
}
