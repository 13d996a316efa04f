#include "expcap/capture/image_io.h"

#include <dlfcn.h>

#include <type_traits>

#include "expcap/base/error.h"

namespace expcap::capture {
namespace {

// The exact types of the two functions, checked against OpenCV's header (decltype does not use
// them, so nothing is linked); their symbols are these types' Itanium-ABI names, which the
// library's SONAME (EXPCAP_IMGCODECS_SONAME, from CMake's imported target) keeps stable.
using ImreadFn = cv::Mat (*)(const cv::String&, int);
using ImencodeFn = bool (*)(const cv::String&, cv::InputArray, std::vector<uchar>&,
                            const std::vector<int>&);
static_assert(std::is_same_v<decltype(&cv::imread), ImreadFn>);
static_assert(std::is_same_v<decltype(&cv::imencode), ImencodeFn>);
static_assert(std::is_same_v<cv::String, std::string> && std::is_same_v<uchar, uint8_t>);
constexpr char kImread[] = "_ZN2cv6imreadERKNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEEi";
constexpr char kImencode[] =
    "_ZN2cv8imencodeERKNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEERKNS_11_InputArrayERSt"
    "6vectorIhSaIhEERKSB_IiSaIiEE";

struct Codecs {
  ImreadFn imread = nullptr;
  ImencodeFn imencode = nullptr;
  std::string error;  // why they are not there
};

// Loaded once, on the first image read or written, and kept for the process's life.
const Codecs& Loaded() {
  static const Codecs codecs = [] {
    Codecs c;
    void* lib = ::dlopen(EXPCAP_IMGCODECS_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (lib == nullptr) {
      const char* why = ::dlerror();
      c.error = why != nullptr ? why : EXPCAP_IMGCODECS_SONAME;
      return c;
    }
    c.imread = reinterpret_cast<ImreadFn>(::dlsym(lib, kImread));
    c.imencode = reinterpret_cast<ImencodeFn>(::dlsym(lib, kImencode));
    if (c.imread == nullptr || c.imencode == nullptr) {
      c.error = std::string(EXPCAP_IMGCODECS_SONAME) + " has no cv::imread/cv::imencode";
    }
    return c;
  }();
  Require(codecs.error.empty(),
          "cannot read or write images: OpenCV's imgcodecs did not load (" + codecs.error +
              "; Debian package libopencv-imgcodecs406)");
  return codecs;
}

}  // namespace

cv::Mat ReadImage(const std::filesystem::path& path, int flags) {
  return Loaded().imread(path.string(), flags);
}

bool EncodeImage(const std::string& ext, const cv::Mat& image, std::vector<uint8_t>& bytes,
                 const std::vector<int>& params) {
  return Loaded().imencode(ext, image, bytes, params);
}

}  // namespace expcap::capture
