#include "expcap/speech/text.h"

#include <algorithm>

#include "expcap/base/error.h"
#include "mecab_reader.h"
#include "utf8.h"

namespace expcap::speech {
namespace {

bool IsAscii(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return static_cast<unsigned char>(c) < 0x80; });
}

void Append(std::vector<Mora>& to, const std::vector<Mora>& more) {
  for (const Mora& m : more) {
    // One pause between two phrases, whatever the tokens said.
    if (m.kind == MoraKind::kPause && !to.empty() && to.back().kind == MoraKind::kPause) {
      to.back().sentence_end = to.back().sentence_end || m.sentence_end;
      to.back().kana = to.back().sentence_end ? "。" : "、";
      continue;
    }
    // ー at the start of a token lengthens the previous token's last vowel.
    if (m.kind == MoraKind::kLong && !to.empty() && to.back().kind == MoraKind::kSyllable) {
      Mora l = m;
      l.vowel = to.back().vowel;
      to.push_back(l);
      continue;
    }
    to.push_back(m);
  }
}

}  // namespace

std::string MecabPronunciation(std::string_view utf8, const std::string& dicdir) {
  std::string out;
  for (const auto& t : mecab::Tokenize(utf8, dicdir)) out += t.pronunciation;
  return out;
}

Reading ReadText(std::string_view utf8, const TextOptions& options) {
  options.Check();
  DecodeUtf8(utf8);  // throws for invalid UTF-8 before anything else looks at it
  Reading r;
  if (IsAscii(utf8)) {
    r.morae = RomajiToMorae(utf8, &r.unread);
  } else if (options.reader == TextOptions::Reader::kLiteral) {
    r.morae = KanaToMorae(utf8, &r.unread);
  } else {
    for (const auto& token : mecab::Tokenize(utf8, options.mecab_dicdir)) {
      // An unknown word in Latin letters is read as romaji; else its surface as kana (kanji that
      // MeCab cannot read end up in `unread`).
      const bool romaji = !token.known && IsAscii(token.surface);
      Append(r.morae, romaji ? RomajiToMorae(token.surface, &r.unread)
                             : KanaToMorae(token.pronunciation, &r.unread));
    }
  }
  const bool speaks = std::any_of(r.morae.begin(), r.morae.end(), [](const Mora& m) {
    return m.kind == MoraKind::kSyllable || m.kind == MoraKind::kNasal;
  });
  Require(speaks, "nothing to say: no kana, romaji or readable kanji in the text");
  return r;
}

}  // namespace expcap::speech
