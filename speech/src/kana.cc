// Kana and romaji to morae: one katakana table (hiragana is mapped onto katakana first), the
// combination rules for small kana (palatalised キャ, foreign-sound ファ, ティ), ン, ッ and ー, and
// a greedy romaji reader that spells morae back through the same table.
#include <algorithm>
#include <array>
#include <cctype>
#include <map>
#include <string>
#include <utility>

#include "expcap/base/error.h"
#include "expcap/speech/text.h"
#include "utf8.h"

namespace expcap::speech {
namespace {

struct KanaSound {
  const char* consonant;
  char vowel;
};

// Full-size katakana (U+30A1..U+30FA) -> consonant and vowel. Hepburn consonants: shi, chi, tsu,
// fu, ji; ヂ/ヅ sound as ジ/ズ; ヲ as o (modern pronunciation); ヰ/ヱ as i/e.
const std::map<char32_t, KanaSound>& KanaTable() {
  static const std::map<char32_t, KanaSound> table = [] {
    std::map<char32_t, KanaSound> t;
    auto row = [&](std::u32string_view kana, std::array<const char*, 5> consonants) {
      const char vowels[5] = {'a', 'i', 'u', 'e', 'o'};
      for (size_t k = 0; k < kana.size() && k < 5; ++k) {
        if (kana[k] != U'_') t[kana[k]] = {consonants[k], vowels[k]};
      }
    };
    row(U"アイウエオ", {"", "", "", "", ""});
    row(U"カキクケコ", {"k", "k", "k", "k", "k"});
    row(U"ガギグゲゴ", {"g", "g", "g", "g", "g"});
    row(U"サシスセソ", {"s", "sh", "s", "s", "s"});
    row(U"ザジズゼゾ", {"z", "j", "z", "z", "z"});
    row(U"タチツテト", {"t", "ch", "ts", "t", "t"});
    row(U"ダヂヅデド", {"d", "j", "z", "d", "d"});
    row(U"ナニヌネノ", {"n", "n", "n", "n", "n"});
    row(U"ハヒフヘホ", {"h", "h", "f", "h", "h"});
    row(U"バビブベボ", {"b", "b", "b", "b", "b"});
    row(U"パピプペポ", {"p", "p", "p", "p", "p"});
    row(U"マミムメモ", {"m", "m", "m", "m", "m"});
    row(U"ヤ_ユ_ヨ", {"y", "", "y", "", "y"});
    row(U"ラリルレロ", {"r", "r", "r", "r", "r"});
    row(U"ワヰ_ヱヲ", {"w", "", "", "", ""});
    t[U'ヴ'] = {"v", 'u'};
    return t;
  }();
  return table;
}

bool IsSmallYa(char32_t c) { return c == U'ャ' || c == U'ュ' || c == U'ョ'; }
char SmallYaVowel(char32_t c) { return c == U'ャ' ? 'a' : c == U'ュ' ? 'u' : 'o'; }
bool IsSmallVowel(char32_t c) {
  return c == U'ァ' || c == U'ィ' || c == U'ゥ' || c == U'ェ' || c == U'ォ' || c == U'ヮ';
}
char SmallVowel(char32_t c) {
  switch (c) {
    case U'ァ': case U'ヮ': return 'a';
    case U'ィ': return 'i';
    case U'ゥ': return 'u';
    case U'ェ': return 'e';
    default: return 'o';
  }
}

// Hiragana (U+3041..U+3096) -> katakana (+0x60); ゝゞ and the rest unchanged.
char32_t ToKatakana(char32_t c) { return (c >= 0x3041 && c <= 0x3096) ? c + 0x60 : c; }

bool IsPhraseBreak(char32_t c) { return c == U'、' || c == U'，' || c == U','; }
bool IsSentenceEnd(char32_t c) {
  return c == U'。' || c == U'．' || c == U'！' || c == U'？' || c == U'.' || c == U'!' ||
         c == U'?' || c == U'…';
}
bool IsSpace(char32_t c) { return c == U' ' || c == U'\t' || c == U'\n' || c == U'\r' || c == U'　'; }

Mora Pause(bool sentence_end) {
  Mora m;
  m.kind = MoraKind::kPause;
  m.sentence_end = sentence_end;
  m.kana = sentence_end ? "。" : "、";
  return m;
}

// The previous vowel for ー and for romaji long marks; 0 when there is none.
char PreviousVowel(const std::vector<Mora>& morae) {
  for (auto it = morae.rbegin(); it != morae.rend(); ++it) {
    if (it->kind == MoraKind::kSyllable || it->kind == MoraKind::kLong) return it->vowel;
    if (it->kind == MoraKind::kPause) return 0;
    if (it->kind == MoraKind::kNasal) return 0;
  }
  return 0;
}

// Repeated pauses collapse into one (the stronger wins): "。、" is one sentence end.
void PushPause(std::vector<Mora>& morae, bool sentence_end) {
  if (!morae.empty() && morae.back().kind == MoraKind::kPause) {
    if (sentence_end && !morae.back().sentence_end) morae.back() = Pause(true);
    return;
  }
  morae.push_back(Pause(sentence_end));
}

// Spelling of (consonant, vowel) in katakana, the inverse of the table and combination rules.
std::string KanaFor(const std::string& consonant, char vowel) {
  static const std::map<std::pair<std::string, char>, std::string> inverse = [] {
    std::map<std::pair<std::string, char>, std::string> inv;
    for (const auto& [kana, sound] : KanaTable()) {
      auto key = std::make_pair(std::string(sound.consonant), sound.vowel);
      // Prefer the ordinary kana: ジ over ヂ, ズ over ヅ, オ over ヲ, イ over ヰ, エ over ヱ.
      if (kana == U'ヂ' || kana == U'ヅ' || kana == U'ヲ' || kana == U'ヰ' || kana == U'ヱ') continue;
      inv[key] = EncodeUtf8(kana);
    }
    // Palatalised: the i-column kana + small ャュョ.
    const std::pair<const char*, const char*> palatal[] = {
        {"ky", "キ"}, {"gy", "ギ"}, {"sh", "シ"}, {"j", "ジ"}, {"ch", "チ"}, {"ny", "ニ"},
        {"hy", "ヒ"}, {"by", "ビ"}, {"py", "ピ"}, {"my", "ミ"}, {"ry", "リ"}, {"dy", "デ"},
        {"ty", "テ"}};
    for (const auto& [c, base] : palatal) {
      inv[{c, 'a'}] = std::string(base) + "ャ";
      inv[{c, 'u'}] = std::string(base) + "ュ";
      inv[{c, 'o'}] = std::string(base) + "ョ";
    }
    inv[{"sh", 'e'}] = "シェ";
    inv[{"j", 'e'}] = "ジェ";
    inv[{"ch", 'e'}] = "チェ";
    inv[{"t", 'i'}] = "ティ";
    inv[{"d", 'i'}] = "ディ";
    inv[{"t", 'u'}] = "トゥ";
    inv[{"d", 'u'}] = "ドゥ";
    inv[{"w", 'i'}] = "ウィ";
    inv[{"w", 'e'}] = "ウェ";
    inv[{"w", 'o'}] = "ウォ";
    inv[{"ts", 'a'}] = "ツァ";
    inv[{"ts", 'i'}] = "ツィ";
    inv[{"ts", 'e'}] = "ツェ";
    inv[{"ts", 'o'}] = "ツォ";
    inv[{"y", 'e'}] = "イェ";
    const std::pair<char, const char*> small[] = {{'a', "ァ"}, {'i', "ィ"}, {'e', "ェ"}, {'o', "ォ"}};
    for (const auto& [v, kana] : small) {
      inv[{"f", v}] = std::string("フ") + kana;
      inv[{"v", v}] = std::string("ヴ") + kana;
    }
    return inv;
  }();
  auto it = inverse.find({consonant, vowel});
  if (it != inverse.end()) return it->second;
  return inverse.at({"", vowel});  // no kana for this pair: the vowel alone
}

Mora Syllable(std::string consonant, char vowel) {
  Mora m;
  m.kind = MoraKind::kSyllable;
  m.kana = KanaFor(consonant, vowel);
  m.consonant = std::move(consonant);
  m.vowel = vowel;
  return m;
}

Mora Special(MoraKind kind, char vowel = 0) {
  Mora m;
  m.kind = kind;
  m.vowel = vowel;
  m.kana = kind == MoraKind::kNasal ? "ン" : kind == MoraKind::kSokuon ? "ッ" : "ー";
  return m;
}

}  // namespace

bool IsLabial(std::string_view consonant) {
  return !consonant.empty() && (consonant[0] == 'p' || consonant[0] == 'b' || consonant[0] == 'm');
}

std::vector<Mora> KanaToMorae(std::string_view utf8, std::vector<std::string>* unread) {
  const std::u32string text = DecodeUtf8(utf8);
  std::vector<Mora> morae;
  for (size_t k = 0; k < text.size(); ++k) {
    const char32_t c = ToKatakana(text[k]);
    const char32_t next = k + 1 < text.size() ? ToKatakana(text[k + 1]) : 0;
    if (IsSpace(c)) continue;
    if (IsPhraseBreak(c) || IsSentenceEnd(c)) {
      PushPause(morae, IsSentenceEnd(c));
      continue;
    }
    if (c == U'ン') {
      morae.push_back(Special(MoraKind::kNasal));
      continue;
    }
    if (c == U'ッ') {
      morae.push_back(Special(MoraKind::kSokuon));
      continue;
    }
    if (c == U'ー' || c == U'〜' || c == U'～') {
      const char v = PreviousVowel(morae);
      if (v != 0) {
        morae.push_back(Special(MoraKind::kLong, v));
      } else if (unread != nullptr) {
        unread->push_back(EncodeUtf8(text[k]));  // a long mark with no vowel before it
      }
      continue;
    }
    auto it = KanaTable().find(c);
    if (it == KanaTable().end()) {
      if (IsSmallVowel(c) || IsSmallYa(c)) {  // a small kana alone reads as its vowel
        morae.push_back(Syllable(IsSmallYa(c) ? "y" : "", IsSmallYa(c) ? SmallYaVowel(c) : SmallVowel(c)));
      } else if (unread != nullptr) {
        unread->push_back(EncodeUtf8(text[k]));
      }
      continue;
    }
    const size_t first = k;
    std::string consonant = it->second.consonant;
    char vowel = it->second.vowel;
    if (IsSmallYa(next)) {
      // Palatalised mora: キャ = ky+a; シャ, チャ, ジャ keep their consonant (sh, ch, j).
      if (consonant != "sh" && consonant != "ch" && consonant != "j") consonant += "y";
      vowel = SmallYaVowel(next);
      ++k;
    } else if (IsSmallVowel(next)) {
      // Foreign sounds: ファ = f+a, ティ = t+i, ウィ = w+i, シェ = sh+e.
      if (consonant.empty() && vowel == 'u') consonant = "w";
      vowel = SmallVowel(next);
      ++k;
    }
    morae.push_back(Syllable(consonant, vowel));
    // The kana as written, so that the synthesiser reads what the text said (ヂ stays ヂ).
    std::u32string written = text.substr(first, k - first + 1);
    for (char32_t& ch : written) ch = ToKatakana(ch);
    morae.back().kana = EncodeUtf8(written);
  }
  return morae;
}

std::vector<Mora> RomajiToMorae(std::string_view text, std::vector<std::string>* unread) {
  // Lower-case ASCII; macrons (ā ī ū ē ō) and circumflexes become vowel + '-'.
  std::string s;
  for (char32_t c : DecodeUtf8(text)) {
    const std::u32string_view macron_a = U"āâĀÂ", macron_i = U"īîĪÎ", macron_u = U"ūûŪÛ",
                              macron_e = U"ēêĒÊ", macron_o = U"ōôŌÔ";
    if (macron_a.find(c) != std::u32string_view::npos) s += "a-";
    else if (macron_i.find(c) != std::u32string_view::npos) s += "i-";
    else if (macron_u.find(c) != std::u32string_view::npos) s += "u-";
    else if (macron_e.find(c) != std::u32string_view::npos) s += "e-";
    else if (macron_o.find(c) != std::u32string_view::npos) s += "o-";
    else if (c < 0x80) s += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    else if (unread != nullptr) unread->push_back(EncodeUtf8(c));
  }
  auto is_vowel = [](char c) { return c == 'a' || c == 'i' || c == 'u' || c == 'e' || c == 'o'; };
  // Consonant spellings, longest first; aliases (Kunrei: si, ti, tu, hu, zi; sy, ty, zy, jy) map to
  // the Hepburn consonant. A consonant + "i" with a special reading (shi, chi, ji) comes from the
  // onset alone.
  static const std::vector<std::pair<std::string, std::string>> onsets = {
      {"tch", "ch"}, {"sh", "sh"}, {"ch", "ch"}, {"ts", "ts"}, {"sy", "sh"}, {"ty", "ch"},
      {"cy", "ch"}, {"zy", "j"}, {"jy", "j"}, {"ky", "ky"}, {"gy", "gy"}, {"ny", "ny"},
      {"hy", "hy"}, {"by", "by"}, {"py", "py"}, {"my", "my"}, {"ry", "ry"}, {"dy", "dy"},
      {"k", "k"}, {"g", "g"}, {"s", "s"}, {"z", "z"}, {"j", "j"}, {"t", "t"}, {"d", "d"},
      {"n", "n"}, {"h", "h"}, {"f", "f"}, {"b", "b"}, {"p", "p"}, {"m", "m"}, {"y", "y"},
      {"r", "r"}, {"l", "r"}, {"w", "w"}, {"v", "v"}, {"c", "k"}};
  std::vector<Mora> morae;
  size_t k = 0;
  while (k < s.size()) {
    const char c = s[k];
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r') { ++k; continue; }
    if (c == ',' ) { PushPause(morae, false); ++k; continue; }
    if (c == '.' || c == '!' || c == '?') { PushPause(morae, true); ++k; continue; }
    if (c == '-') {
      const char v = PreviousVowel(morae);
      if (v != 0) morae.push_back(Special(MoraKind::kLong, v));
      ++k;
      continue;
    }
    if (c == '\'') { ++k; continue; }  // n'a: the apostrophe only separated N from the vowel
    if (is_vowel(c)) { morae.push_back(Syllable("", c)); ++k; continue; }
    // N: n before a consonant other than y, before an apostrophe, or at the end; "nn" + vowel is
    // one N followed by n + vowel ("konnichiwa"), n + "n'"/end handled alike.
    if (c == 'n') {
      const char next = k + 1 < s.size() ? s[k + 1] : '\0';
      if (!is_vowel(next) && next != 'y') {
        morae.push_back(Special(MoraKind::kNasal));
        ++k;
        continue;
      }
    }
    // Q: a doubled consonant letter ("kk", "pp", "ss"), or "tch".
    if (k + 1 < s.size() && s[k + 1] == c && c != 'n' && std::isalpha(static_cast<unsigned char>(c))) {
      morae.push_back(Special(MoraKind::kSokuon));
      ++k;
      continue;
    }
    if (s.compare(k, 3, "tch") == 0) {
      morae.push_back(Special(MoraKind::kSokuon));
      ++k;
      continue;
    }
    bool matched = false;
    for (const auto& [spelling, consonant] : onsets) {
      if (s.compare(k, spelling.size(), spelling) != 0) continue;
      const size_t v = k + spelling.size();
      if (v >= s.size() || !is_vowel(s[v])) continue;
      std::string cons = consonant;
      const char vowel = s[v];
      // si -> shi, ti -> chi, tu -> tsu, hu -> fu, zi -> ji, di -> ji (Kunrei spellings).
      if (vowel == 'i' && cons == "s") cons = "sh";
      if (vowel == 'i' && (cons == "t")) cons = "ch";
      if (vowel == 'u' && cons == "t") cons = "ts";
      if (vowel == 'u' && cons == "h") cons = "f";
      if (vowel == 'i' && cons == "z") cons = "j";
      if (vowel == 'i' && cons == "y") cons = "";
      if (vowel == 'u' && cons == "w") cons = "";
      if ((vowel == 'i' || vowel == 'e') && cons.size() == 2 && cons[1] == 'y' && cons != "sh") {
        cons.pop_back();  // "kye" is not a Japanese mora: read as "ke"
      }
      morae.push_back(Syllable(cons, vowel));
      k = v + 1;
      matched = true;
      break;
    }
    if (!matched) {
      if (unread != nullptr) unread->push_back(std::string(1, c));
      ++k;
    }
  }
  return morae;
}

std::string MoraeToKana(const std::vector<Mora>& morae) {
  std::string out;
  for (const Mora& m : morae) out += m.kana;
  return out;
}

std::string MoraeToRomaji(const std::vector<Mora>& morae) {
  std::string out;
  for (const Mora& m : morae) {
    if (!out.empty()) out += '.';
    switch (m.kind) {
      case MoraKind::kSyllable: out += m.consonant + std::string(1, m.vowel); break;
      case MoraKind::kNasal: out += "N"; break;
      case MoraKind::kSokuon: out += "Q"; break;
      case MoraKind::kLong: out += "-"; break;
      case MoraKind::kPause: out += m.sentence_end ? "__" : "_"; break;
    }
  }
  return out;
}

}  // namespace expcap::speech
