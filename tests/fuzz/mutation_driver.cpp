// A driver for a libFuzzer target where clang cannot build it (the request handler: LibTorch): runs every
// seed, then random mutations of them (flip, overwrite, insert, erase, duplicate, splice) until
// -max_total_time seconds have passed. No coverage feedback. Takes libFuzzer's flags that run_fuzzer.sh
// gives (-max_total_time=S, -artifact_prefix=P; others are ignored) and corpus directories. An input that
// aborts (a failed invariant, a sanitizer report with abort_on_error=1, a crash) is written to
// P + "crash-input" first.
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
/// Optional: a target with threads of its own stops them here, before the statics go.
extern "C" void VemxFuzzTeardown() __attribute__((weak));

namespace {

const std::string* g_current = nullptr;
char g_crash_file[4096] = "crash-input";

void on_fatal_signal(int signal) {
  if (g_current) {
    const int fd = ::open(g_crash_file, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd >= 0) {
      [[maybe_unused]] auto n = ::write(fd, g_current->data(), g_current->size());
      ::close(fd);
    }
  }
  std::signal(signal, SIG_DFL);
  std::raise(signal);
}

std::string mutate(std::string input, const std::vector<std::string>& corpus, std::mt19937_64& rng) {
  auto pick = [&](std::size_t n) { return n == 0 ? 0 : std::size_t(rng() % n); };
  const int mutations = 1 + int(rng() % 8);
  for (int m = 0; m < mutations; ++m) {
    switch (rng() % 6) {
      case 0:  // flip a bit
        if (!input.empty()) input[pick(input.size())] ^= char(1 << (rng() % 8));
        break;
      case 1:  // overwrite a byte with an interesting value
        if (!input.empty()) {
          static constexpr std::uint8_t kInteresting[] = {0, 1, 0x7f, 0x80, 0xff, 0x10, 0x20, 0x40};
          input[pick(input.size())] = char(rng() % 2 ? kInteresting[rng() % 8] : std::uint8_t(rng()));
        }
        break;
      case 2: {  // insert random bytes
        std::string bytes(1 + pick(16), '\0');
        for (char& c : bytes) c = char(rng());
        input.insert(pick(input.size() + 1), bytes);
        break;
      }
      case 3:  // erase a range
        if (!input.empty()) {
          const std::size_t at = pick(input.size());
          input.erase(at, 1 + pick(std::min<std::size_t>(32, input.size() - at)));
        }
        break;
      case 4:  // duplicate a range
        if (!input.empty()) {
          const std::size_t at = pick(input.size());
          input.insert(pick(input.size() + 1), input.substr(at, 1 + pick(64)));
        }
        break;
      case 5: {  // splice with another input
        const std::string& other = corpus[pick(corpus.size())];
        if (!other.empty()) input = input.substr(0, pick(input.size() + 1)) + other.substr(pick(other.size()));
        break;
      }
    }
  }
  if (input.size() > 1u << 16) input.resize(1u << 16);
  return input;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10;
  std::vector<std::string> corpus;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("-max_total_time=", 0) == 0) {
      seconds = std::stod(arg.substr(16));
    } else if (arg.rfind("-artifact_prefix=", 0) == 0) {
      std::snprintf(g_crash_file, sizeof g_crash_file, "%scrash-input", arg.substr(17).c_str());
    } else if (arg.rfind("-", 0) != 0) {
      for (const auto& f : std::filesystem::directory_iterator(arg)) {
        std::ifstream in(f.path(), std::ios::binary);
        corpus.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      }
    }
  }
  if (corpus.empty()) corpus.emplace_back();
  for (int s : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) std::signal(s, on_fatal_signal);
  std::uint64_t executions = 0;
  auto run = [&](const std::string& input) {
    g_current = &input;
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(input.data()), input.size());
    g_current = nullptr;
    ++executions;
  };
  for (const std::string& seed : corpus) run(seed);
  std::mt19937_64 rng(20261217);
  const auto start = std::chrono::steady_clock::now();
  const auto until = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
  while (std::chrono::steady_clock::now() < until) run(mutate(corpus[std::size_t(rng() % corpus.size())], corpus, rng));
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("mutation_driver: %llu executions in %.0f s (%zu seeds), 0 crashes\n", static_cast<unsigned long long>(executions), elapsed,
              corpus.size());
  std::fflush(stdout);
  if (VemxFuzzTeardown) VemxFuzzTeardown();
  return 0;
}
