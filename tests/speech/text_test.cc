// The text rules of paper 5.2 (2) against hand-written expectations: one test per rule.
#include <cmath>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/speech/text.h"
#include "expcap/speech/timing.h"

namespace expcap::speech {
namespace {

std::string Kana(std::string_view s) { return MoraeToRomaji(KanaToMorae(s)); }
std::string Romaji(std::string_view s) { return MoraeToRomaji(RomajiToMorae(s)); }
std::string Read(std::string_view s) { return MoraeToRomaji(ReadText(s).morae); }

TEST(Kana, HiraganaAndKatakanaReadAlike) {
  EXPECT_EQ(Kana("あいうえお"), "a.i.u.e.o");
  EXPECT_EQ(Kana("アイウエオ"), "a.i.u.e.o");
  EXPECT_EQ(Kana("かきくけこ"), "ka.ki.ku.ke.ko");
  EXPECT_EQ(Kana("さしすせそ"), "sa.shi.su.se.so");
  EXPECT_EQ(Kana("たちつてと"), "ta.chi.tsu.te.to");
  EXPECT_EQ(Kana("はひふへほ"), "ha.hi.fu.he.ho");
  EXPECT_EQ(Kana("ぱぴぷぺぽ"), "pa.pi.pu.pe.po");
  EXPECT_EQ(Kana("ばびぶべぼ"), "ba.bi.bu.be.bo");
  EXPECT_EQ(Kana("まみむめも"), "ma.mi.mu.me.mo");
  EXPECT_EQ(Kana("やゆよわを"), "ya.yu.yo.wa.o");
  EXPECT_EQ(Kana("サクラ"), Kana("さくら"));
}

TEST(Kana, SyllabicNasal) {
  EXPECT_EQ(Kana("こんにちは"), "ko.N.ni.chi.ha");  // literal: は as written
  EXPECT_EQ(Kana("さんぽ"), "sa.N.po");
  EXPECT_EQ(Kana("ほん"), "ho.N");
  const auto m = KanaToMorae("ン");
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].kind, MoraKind::kNasal);
}

TEST(Kana, SokuonIsItsOwnMora) {
  EXPECT_EQ(Kana("きって"), "ki.Q.te");
  EXPECT_EQ(Kana("がっこう"), "ga.Q.ko.u");
  EXPECT_EQ(Kana("ラッパ"), "ra.Q.pa");
}

TEST(Kana, LongVowelMarkLengthensThePreviousVowel) {
  const auto m = KanaToMorae("トーキョー");
  EXPECT_EQ(MoraeToRomaji(m), "to.-.kyo.-");
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[1].kind, MoraKind::kLong);
  EXPECT_EQ(m[1].vowel, 'o');
  EXPECT_EQ(m[3].vowel, 'o');
  EXPECT_EQ(Kana("ラーメン"), "ra.-.me.N");
  // A long mark with no vowel before it is not read.
  std::vector<std::string> unread;
  EXPECT_EQ(MoraeToRomaji(KanaToMorae("ーア", &unread)), "a");
  EXPECT_EQ(unread.size(), 1u);
}

TEST(Kana, PalatalisedMorae) {
  EXPECT_EQ(Kana("きゃきゅきょ"), "kya.kyu.kyo");
  EXPECT_EQ(Kana("しゃしゅしょ"), "sha.shu.sho");
  EXPECT_EQ(Kana("ちゃじゅにょ"), "cha.ju.nyo");
  EXPECT_EQ(Kana("ひゃびゅぴょみゃりゅぎょ"), "hya.byu.pyo.mya.ryu.gyo");
  const auto m = KanaToMorae("キャ");
  ASSERT_EQ(m.size(), 1u);  // one mora, not two
  EXPECT_EQ(m[0].kana, "キャ");
}

TEST(Kana, ForeignSounds) {
  EXPECT_EQ(Kana("ファイル"), "fa.i.ru");
  EXPECT_EQ(Kana("ティー"), "ti.-");
  EXPECT_EQ(Kana("ウィ"), "wi");
  EXPECT_EQ(Kana("シェ"), "she");
}

TEST(Kana, PausesAtPunctuation) {
  EXPECT_EQ(Kana("はい、そうです。"), "ha.i._.so.u.de.su.__");
  EXPECT_EQ(Kana("え？ほんと！"), "e.__.ho.N.to.__");
  // Several marks in a row are one pause, the stronger one.
  EXPECT_EQ(Kana("あ、。い"), "a.__.i");
  // Spaces are not pauses.
  EXPECT_EQ(Kana("あ い"), "a.i");
}

TEST(Kana, OtherCharactersAreReportedUnread) {
  std::vector<std::string> unread;
  EXPECT_EQ(MoraeToRomaji(KanaToMorae("あ漢い", &unread)), "a.i");
  ASSERT_EQ(unread.size(), 1u);
  EXPECT_EQ(unread[0], "漢");
}

TEST(Kana, KanaForSynthesisIsKatakana) {
  EXPECT_EQ(MoraeToKana(KanaToMorae("こんにちは、きゃっと")), "コンニチハ、キャット");
}

TEST(Romaji, Syllables) {
  EXPECT_EQ(Romaji("konnichiwa"), "ko.N.ni.chi.wa");
  EXPECT_EQ(Romaji("sushi"), "su.shi");
  EXPECT_EQ(Romaji("tsukue"), "tsu.ku.e");
  EXPECT_EQ(Romaji("Fuji"), "fu.ji");
  // Kunrei spellings read as Hepburn.
  EXPECT_EQ(Romaji("sitatu"), "shi.ta.tsu");
  EXPECT_EQ(Romaji("huzi"), "fu.ji");
}

TEST(Romaji, NasalSokuonLongAndPalatal) {
  EXPECT_EQ(Romaji("sanpo"), "sa.N.po");
  EXPECT_EQ(Romaji("shinbun"), "shi.N.bu.N");
  EXPECT_EQ(Romaji("kan'i"), "ka.N.i");
  EXPECT_EQ(Romaji("kitte"), "ki.Q.te");
  EXPECT_EQ(Romaji("matcha"), "ma.Q.cha");
  EXPECT_EQ(Romaji("tōkyō"), "to.-.kyo.-");
  EXPECT_EQ(Romaji("ra-men"), "ra.-.me.N");
  EXPECT_EQ(Romaji("kyaku"), "kya.ku");
  EXPECT_EQ(Romaji("sha, kyo."), "sha._.kyo.__");
  EXPECT_EQ(MoraeToKana(RomajiToMorae("kyakka")), "キャッカ");
}

TEST(Mecab, KanjiReadThroughTheIpaDictionary) {
  EXPECT_EQ(Read("日本語"), "ni.ho.N.go");
  EXPECT_EQ(Read("東京"), "to.-.kyo.-");
  EXPECT_EQ(Read("学校"), "ga.Q.ko.-");
}

TEST(Mecab, ParticlesArePronouncedNotSpelled) {
  // は as a particle is "wa", へ is "e", を is "o" (the IPA pronunciation field).
  EXPECT_EQ(Read("こんにちは"), "ko.N.ni.chi.wa");
  EXPECT_EQ(Read("私は東京へ行く"), "wa.ta.shi.wa.to.-.kyo.-.e.i.ku");
  EXPECT_EQ(Read("本を読む"), "ho.N.o.yo.mu");
  // Literal reading keeps the spelling.
  TextOptions literal;
  literal.reader = TextOptions::Reader::kLiteral;
  EXPECT_EQ(MoraeToRomaji(ReadText("こんにちは", literal).morae), "ko.N.ni.chi.ha");
}

TEST(Mecab, PunctuationStaysAPause) {
  EXPECT_EQ(Read("はい、そうです。"), "ha.i._.so.-.de.su.__");
}

TEST(Mecab, UnknownWordsFallBackToTheirSurface) {
  // An unknown word in Latin letters is read as romaji; MeCab's tokens around it still read.
  const Reading r = ReadText("sakuraは日本語");
  EXPECT_EQ(MoraeToRomaji(r.morae), "sa.ku.ra.wa.ni.ho.N.go");
  EXPECT_TRUE(r.unread.empty());
}

TEST(ReadText, RefusesTextWithNothingToSay) {
  EXPECT_THROW(ReadText("、。"), Error);
  EXPECT_THROW(ReadText("123"), Error);
  EXPECT_THROW(ReadText(std::string("\xe3\x81", 2)), Error);  // truncated UTF-8
}

TEST(Timing, MoraeLastOneOverTheRate) {
  MoraTimingOptions o;
  o.morae_per_second = 5;
  o.consonant_fraction = 0.4;
  o.lead_in_s = 0;
  const auto p = TimeMorae(KanaToMorae("かあ"), o);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[0].symbol, "k");
  EXPECT_NEAR(p[0].end_s - p[0].start_s, 0.08, 1e-12);
  EXPECT_NEAR(p[1].end_s - p[1].start_s, 0.12, 1e-12);
  EXPECT_NEAR(p[2].start_s, 0.2, 1e-12);
  EXPECT_NEAR(p[2].end_s, 0.4, 1e-12);
}

TEST(Timing, SpecialMoraeAndPauses) {
  MoraTimingOptions o;
  o.morae_per_second = 10;
  o.phrase_pause_s = 0.3;
  o.sentence_pause_s = 0.6;
  o.lead_in_s = 0.05;
  const auto p = TimeMorae(KanaToMorae("きっ、とーん。"), o);
  // k i Q _ t o(long) N __
  ASSERT_EQ(p.size(), 8u);
  EXPECT_EQ(p[2].kind, PhonemeKind::kSokuon);
  EXPECT_NEAR(p[2].end_s - p[2].start_s, 0.1, 1e-12);
  EXPECT_EQ(p[3].kind, PhonemeKind::kPause);
  EXPECT_NEAR(p[3].end_s - p[3].start_s, 0.3, 1e-12);
  EXPECT_TRUE(p[5].long_vowel);
  EXPECT_NEAR(p[5].end_s - p[5].start_s, 0.1 * (1 - o.consonant_fraction) + 0.1, 1e-12);
  EXPECT_EQ(p[6].kind, PhonemeKind::kNasal);
  EXPECT_NEAR(p[7].end_s - p[7].start_s, 0.6, 1e-12);
  for (size_t k = 1; k < p.size(); ++k) EXPECT_DOUBLE_EQ(p[k].start_s, p[k - 1].end_s);
}

TEST(Timing, RefusesBadRates) {
  MoraTimingOptions o;
  o.morae_per_second = 0;
  EXPECT_THROW(o.Check(), Error);
  o.morae_per_second = std::nan("");
  EXPECT_THROW(o.Check(), Error);
}

TEST(Labial, PBMOnly) {
  EXPECT_TRUE(IsLabial("p"));
  EXPECT_TRUE(IsLabial("b"));
  EXPECT_TRUE(IsLabial("m"));
  EXPECT_TRUE(IsLabial("my"));
  EXPECT_FALSE(IsLabial("f"));
  EXPECT_FALSE(IsLabial("w"));
  EXPECT_FALSE(IsLabial("k"));
  EXPECT_FALSE(IsLabial(""));
}

}  // namespace
}  // namespace expcap::speech
