// Says false (pause) or true (resume) on vemx/explore/resume for the tests, as `ros2 topic pub --once` would
// (std_msgs/Bool, reliable, volatile): waits up to 5 s for a reader, writes once, waits for it to be
// acknowledged. Usage: resume_pub DOMAIN true|false [NAMESPACE]; exit 1 when no reader came.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "dds.hpp"
#include "messages.hpp"

int main(int argc, char** argv) {
  using namespace vemx::ros2;
  if (argc < 3 || (std::strcmp(argv[2], "true") != 0 && std::strcmp(argv[2], "false") != 0)) {
    std::fprintf(stderr, "usage: resume_pub DOMAIN true|false [NAMESPACE]\n");
    return 2;
  }
  dds::Participant participant(std::atoi(argv[1]));
  const dds::Writer<msg::Bool> writer(participant, std_msgs_msg_dds__Bool__desc, dds::topic_name(argc > 3 ? argv[3] : "", "vemx/explore/resume"),
                                      dds::kDefaultQos);
  for (int i = 0; i < 500 && writer.matched_readers() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (writer.matched_readers() == 0) {
    std::fprintf(stderr, "resume_pub: no reader of %s\n", writer.topic().c_str());
    return 1;
  }
  writer.write(msg::Bool{std::strcmp(argv[2], "true") == 0});
  return writer.wait_for_acks(std::chrono::milliseconds(2000)) ? 0 : 1;
}
