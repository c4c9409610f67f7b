// live_client.cpp - connect to `reflecta serve` and print the poses it
// streams: per frame, each body's head and hands, until N frames came or
// the server stops. C++17 against the C API; built with find_package:
//
//   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/usr/local
//   cmake --build build-examples && build-examples/live_client unix:/tmp/rf.sock 30
#include <reflecta/reflecta.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

namespace
{

std::string last_error()
{
    std::array<char, 1024> buf{};
    return rf_error_format(buf.data(), buf.size());
}

// The client is a C handle: free it however main returns.
struct client_deleter {
    void operator()(rf_client *c) const
    {
        rf_client_free(c);
    }
};

} // namespace

int main(int argc, char **argv)
{
    const char *addr = argc > 1 ? argv[1] : nullptr; // nullptr: the default socket
    const long want = argc > 2 ? std::strtol(argv[2], nullptr, 10) : 30;
    rf_client_options opt;
    rf_client_options_init(&opt);
    opt.role = "live_client example";
    rf_client *raw = nullptr;
    if (rf_client_connect(&raw, addr, &opt) < 0) {
        std::fprintf(stderr, "live_client: %s\n", last_error().c_str());
        return 1;
    }
    std::unique_ptr<rf_client, client_deleter> client(raw);
    const rf_take_meta *meta = rf_client_meta(raw);
    const rf_hello *hello = rf_client_server_hello(raw);
    std::printf("connected to %s: %zu joints, %.0f fps\n", hello->software, meta->joint_count,
                meta->nominal_fps);
    const int joints[] = {RF_KJ_HEAD, RF_KJ_HAND_LEFT, RF_KJ_HAND_RIGHT};
    long frames = 0;
    while (frames < want) {
        rf_client_event ev;
        int rc = rf_client_next(raw, &ev, 2000);
        if (rc == RF_ECLOSED)
            break;
        if (rc < 0) {
            std::fprintf(stderr, "live_client: %s\n", last_error().c_str());
            return 1;
        }
        if (rc == 0 || ev.msg.kind != RF_MSG_FRAME || !(ev.frame->flags & RF_FRAME_BODY))
            continue;
        frames++;
        std::printf("t=%.3f bodies=%u", ev.frame->t_us / 1e6, ev.frame->body_count);
        for (uint32_t b = 0; b < ev.frame->body_count; b++)
            for (int j : joints) {
                if (meta->joint_set != RF_JOINTS_KINECT2)
                    break;
                const rf_vec3 &p = ev.frame->bodies[b].joints[j].pos;
                std::printf(" %s=(%.3f,%.3f,%.3f)", rf_kinect_joint_name(j), p.x, p.y, p.z);
            }
        std::printf("\n");
    }
    std::printf("%ld frames\n", frames);
    return frames > 0 ? 0 : 1;
}
