// Private to speech/: UTF-8 <-> UTF-32 for the kana tables. Invalid UTF-8 is an Error (the text
// comes from the user).
#pragma once

#include <string>
#include <string_view>

#include "expcap/base/error.h"

namespace expcap::speech {

inline std::u32string DecodeUtf8(std::string_view s) {
  std::u32string out;
  for (size_t k = 0; k < s.size();) {
    const auto b = static_cast<unsigned char>(s[k]);
    int extra = 0;
    char32_t c = 0;
    if (b < 0x80) {
      c = b;
    } else if ((b & 0xE0) == 0xC0) {
      c = b & 0x1F, extra = 1;
    } else if ((b & 0xF0) == 0xE0) {
      c = b & 0x0F, extra = 2;
    } else if ((b & 0xF8) == 0xF0) {
      c = b & 0x07, extra = 3;
    } else {
      throw Error("text is not valid UTF-8 (byte " + std::to_string(k) + ")");
    }
    if (k + static_cast<size_t>(extra) >= s.size() && extra > 0) {
      throw Error("text is not valid UTF-8 (truncated at byte " + std::to_string(k) + ")");
    }
    for (int e = 1; e <= extra; ++e) {
      const auto cont = static_cast<unsigned char>(s[k + static_cast<size_t>(e)]);
      if ((cont & 0xC0) != 0x80) {
        throw Error("text is not valid UTF-8 (byte " + std::to_string(k + static_cast<size_t>(e)) + ")");
      }
      c = (c << 6) | (cont & 0x3F);
    }
    out.push_back(c);
    k += static_cast<size_t>(extra) + 1;
  }
  return out;
}

inline std::string EncodeUtf8(char32_t c) {
  std::string out;
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xC0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
  return out;
}

inline std::string EncodeUtf8(const std::u32string& s) {
  std::string out;
  for (char32_t c : s) out += EncodeUtf8(c);
  return out;
}

}  // namespace expcap::speech
