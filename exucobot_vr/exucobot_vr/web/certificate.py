"""A self-signed certificate for the web viewer's HTTPS (WebXR needs a secure context off
loopback), generated once with the system's ``openssl`` and kept for the next sessions.

The certificate names the served address (``web.host``) and loopback as subject alternative
names, so the headset's browser matches it; the user accepts it once on the headset (the
browser's warning, "Advanced" → "Proceed"), README.
"""

from __future__ import annotations

import ipaddress
import shutil
import ssl
import subprocess
from pathlib import Path

from exucobot_vr.errors import ExucobotVrError

VALID_DAYS = 825
"""The longest validity browsers accept for a TLS server certificate."""


class CertificateError(ExucobotVrError):
    """No certificate could be made or loaded; the message names the file or the tool."""


def subject_alt_names(host: str) -> str:
    names = {"IP:127.0.0.1", "IP:::1", "DNS:localhost"}
    try:
        names.add(f"IP:{ipaddress.ip_address(host)}")
    except ValueError:
        names.add(f"DNS:{host}")
    return ",".join(sorted(names))


def ensure_certificate(directory: Path, host: str) -> tuple[Path, Path]:
    """(cert.pem, key.pem) in ``directory``, generated if missing. A certificate made for
    another host is made anew (its names are in ``host.txt``)."""
    cert, key, names_file = directory / "cert.pem", directory / "key.pem", directory / "host.txt"
    names = subject_alt_names(host)
    if cert.is_file() and key.is_file() and names_file.is_file() \
            and names_file.read_text().strip() == names:
        return cert, key
    openssl = shutil.which("openssl")
    if openssl is None:
        raise CertificateError("web.https needs a certificate and there is no `openssl` to make "
                               f"one; install it (apt-get install openssl) or put cert.pem and "
                               f"key.pem into {directory}")
    directory.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(
        [openssl, "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-sha256",
         "-days", str(VALID_DAYS), "-subj", "/CN=exuCobot headset view",
         "-addext", f"subjectAltName={names}", "-keyout", str(key), "-out", str(cert)],
        capture_output=True, text=True)
    if proc.returncode != 0:
        raise CertificateError(f"openssl could not make a certificate in {directory}: "
                               f"{proc.stderr.strip()[-300:]}")
    key.chmod(0o600)
    names_file.write_text(names)
    return cert, key


def server_context(cert: Path, key: Path) -> ssl.SSLContext:
    """A TLS server context for the certificate; Raises CertificateError naming the files."""
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    try:
        context.load_cert_chain(cert, key)
    except (OSError, ssl.SSLError) as exc:
        raise CertificateError(f"cannot use the certificate {cert} with {key}: {exc}") from exc
    return context
