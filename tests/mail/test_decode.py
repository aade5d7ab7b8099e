"""Any mail — or any bytes — decodes to sender, date, subject and a plain-text body."""

from __future__ import annotations

from email.message import EmailMessage

from hypothesis import given, settings
from hypothesis import strategies as st

from modules.email_server.decode import decode_mail, html_to_text

FIELDS = {
    "id",
    "sender",
    "sender_name",
    "to",
    "date",
    "timestamp",
    "subject",
    "body",
    "message_id",
    "in_reply_to",
    "notes",
}


def message(**headers) -> EmailMessage:
    msg = EmailMessage()
    msg["From"] = headers.pop("sender", "Wolfram Burgard <wolfram@a-wing.local>")
    msg["To"] = "rhino@a-wing.local"
    msg["Subject"] = headers.pop("subject", "Library book")
    msg["Date"] = "Fri, 24 Oct 1997 12:03:57 +0200"
    for k, v in headers.items():
        msg[k.replace("_", "-")] = v
    return msg


def test_plain_mail():
    msg = message(Message_ID="<1@a-wing.local>", In_Reply_To="<0@a-wing.local>")
    msg.set_content("Could you please bring the yellow book to the library?\n")
    m = decode_mail(msg.as_bytes(), "id1")
    assert set(m) == FIELDS
    assert (m["id"], m["sender"], m["sender_name"], m["subject"]) == (
        "id1",
        "wolfram@a-wing.local",
        "Wolfram Burgard",
        "Library book",
    )
    assert m["body"] == "Could you please bring the yellow book to the library?\n"
    assert m["date"] == "Fri, 24 Oct 1997 12:03:57 +0200" and m["timestamp"] == 877687437.0
    assert (m["message_id"], m["in_reply_to"], m["notes"]) == ("<1@a-wing.local>", "<0@a-wing.local>", [])


def test_multipart_alternative_takes_the_plain_text():
    msg = message()
    msg.set_content("plain text wins")
    msg.add_alternative("<html><body><p>html loses</p></body></html>", subtype="html")
    assert decode_mail(msg.as_bytes())["body"].strip() == "plain text wins"


def test_html_only_mail_gives_the_visible_text():
    msg = message()
    msg.set_content(
        "<html><head><style>p {color: red}</style></head><body><p>Bring "
        "the <b>red</b> letter&nbsp;to Jan.</p>"
        "<script>alert(1)</script><div>Thanks</div></body></html>",
        subtype="html",
    )
    m = decode_mail(msg.as_bytes())
    assert m["body"] == "Bring the red letter to Jan.\nThanks"
    assert any("HTML-only" in n for n in m["notes"])


def test_charsets_declared_and_not():
    latin = (
        b"From: jan@a-wing.local\nSubject: =?iso-8859-1?q?Gr=FC=DFe?=\nContent-Type: text/plain; "
        b"charset=iso-8859-1\n\nBring die gr\xfcne Mappe\n"
    )
    m = decode_mail(latin)
    assert m["subject"] == "Grüße" and m["body"] == "Bring die grüne Mappe\n"
    undeclared = (
        b"From: jan@a-wing.local\nSubject: x\n\nBring die gr\xfcne Mappe\n"  # not UTF-8, says nothing
    )
    m = decode_mail(undeclared)
    assert m["body"] == "Bring die gr\ufffdne Mappe\n" and any("replaced" in n for n in m["notes"])
    bogus = b"From: jan@a-wing.local\nContent-Type: text/plain; charset=klingon\n\nqapla\n"
    assert decode_mail(bogus)["body"] == "qapla\n"


def test_attachments_are_left_out():
    msg = message()
    msg.set_content("see the attached plan")
    msg.add_attachment(bytes(range(256)) * 100, maintype="application", subtype="pdf", filename="plan.pdf")
    msg.add_attachment(b"\x89PNG\r\n\x1a\n" + b"\x00" * 500, maintype="image", subtype="png")
    m = decode_mail(msg.as_bytes())
    assert m["body"].strip() == "see the attached plan"
    assert sum("left out" in n for n in m["notes"]) == 2


def test_empty_and_headerless_and_huge():
    assert decode_mail(b"")["body"] == "" and decode_mail(b"")["sender"] == ""
    m = decode_mail(b"Return-Path: <oleg@a-wing.local>\n\n", delivered_at=877687437.0)
    assert m["sender"] == "oleg@a-wing.local" and m["timestamp"] == 877687437.0 and len(m["notes"]) == 2
    msg = message()
    msg.set_content("x" * 1_000_000)
    assert len(decode_mail(msg.as_bytes())["body"]) >= 1_000_000


def test_bad_date_and_headers():
    m = decode_mail(b"From: =?utf-8?b?broken\nDate: the day after tomorrow\nSubject: a\n\tcontinued\n\nbody")
    assert m["timestamp"] is None and any("Date" in n for n in m["notes"])
    assert "\n" not in m["subject"]


def test_html_to_text_survives_broken_markup():
    assert html_to_text("<p>one<p>two</div></b><<>").startswith("one\ntwo")


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=3000))
def test_random_bytes_never_crash_the_decoder(raw):
    m = decode_mail(raw, "x", 1.0)
    assert set(m) == FIELDS and isinstance(m["body"], str) and isinstance(m["notes"], list)


headers = st.lists(
    st.tuples(
        st.sampled_from(
            [
                "From",
                "Subject",
                "Date",
                "Content-Type",
                "Content-Transfer-Encoding",
                "MIME-Version",
                "Content-Disposition",
                "In-Reply-To",
                "References",
            ]
        ),
        st.text(max_size=60),
    ),
    max_size=8,
)


@settings(max_examples=300, deadline=None)
@given(headers, st.binary(max_size=2000))
def test_mail_shaped_random_input_never_crashes_the_decoder(hs, body):
    raw = "".join(f"{k}: {v}\n" for k, v in hs).encode("utf-8", "surrogateescape") + b"\n" + body
    m = decode_mail(raw)
    assert isinstance(m["subject"], str) and "\n" not in m["subject"] and isinstance(m["body"], str)
