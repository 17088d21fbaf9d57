"""HTTPS for the capture page on the LAN: the user's certificate, or a self-signed one made on first use.

Pointer Events' extras (coalesced samples, pressure) need a secure context
off localhost, so ``--lan`` serves HTTPS. A certificate the user gives
(``cert_file`` + ``key_file``) is used as it is; otherwise one is generated
once per directory (``cert_dir``, default ``$XDG_DATA_HOME/softlab/touchscreen``
or ``~/.local/share/softlab/touchscreen``) with the `cryptography` library:
an EC P-256 key (file mode 0600) and a certificate valid two years for the
host names and addresses the page is served on, so the participant's device
accepts it once and keeps accepting it on later runs. A certificate that no
longer covers the address in use, or has expired, is made again.
"""

from __future__ import annotations

import datetime as _dt
import ipaddress
import os
import ssl
from pathlib import Path

from softlab.errors import SoftlabError

CERT_NAME, KEY_NAME = "capture-cert.pem", "capture-key.pem"


def default_cert_dir() -> Path:
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "softlab" / "touchscreen"


def _covers(cert_path: Path, host: str) -> bool:
    from cryptography import x509

    try:
        cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except (OSError, ValueError, x509.ExtensionNotFound):
        return False
    now = _dt.datetime.now(_dt.timezone.utc)
    if not cert.not_valid_before_utc <= now <= cert.not_valid_after_utc - _dt.timedelta(days=1):
        return False
    try:
        return ipaddress.ip_address(host) in san.get_values_for_type(x509.IPAddress)
    except ValueError:
        return host in san.get_values_for_type(x509.DNSName)


def self_signed(cert_dir: Path, host: str) -> tuple[Path, Path]:
    """(certificate, key) in ``cert_dir`` covering ``host`` (and localhost), made if missing or stale."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    cert_dir = Path(cert_dir)
    cert_path, key_path = cert_dir / CERT_NAME, cert_dir / KEY_NAME
    if cert_path.is_file() and key_path.is_file() and _covers(cert_path, host):
        return cert_path, key_path
    try:
        cert_dir.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError as exc:
        raise SoftlabError(f"cannot make the capture page's certificate directory {cert_dir}: {exc.strerror}",
                           hint="set the touchscreen's cert_dir to a writable directory, or give cert_file and "
                                "key_file") from None
    key = ec.generate_private_key(ec.SECP256R1())
    names: list[x509.GeneralName] = [x509.DNSName("localhost"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]
    try:
        addr = ipaddress.ip_address(host)
        if str(addr) != "127.0.0.1":
            names.append(x509.IPAddress(addr))
    except ValueError:
        names.append(x509.DNSName(host))
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"softlab capture page ({host})")])
    now = _dt.datetime.now(_dt.timezone.utc)
    cert = (x509.CertificateBuilder().subject_name(subject).issuer_name(subject).public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - _dt.timedelta(minutes=5)).not_valid_after(now + _dt.timedelta(days=730))
            .add_extension(x509.SubjectAlternativeName(names), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .sign(key, hashes.SHA256()))
    key_bytes = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                  serialization.NoEncryption())
    fd = os.open(key_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as fh:
        fh.write(key_bytes)
    os.chmod(key_path, 0o600)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return cert_path, key_path


def server_context(cert_file: Path, key_file: Path) -> ssl.SSLContext:
    """A TLS server context (TLS 1.2 at least) from PEM files; a clear error when they do not load."""
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.minimum_version = ssl.TLSVersion.TLSv1_2
    try:
        ctx.load_cert_chain(str(cert_file), str(key_file))
    except (OSError, ssl.SSLError) as exc:
        raise SoftlabError(f"cannot load the capture page's certificate {cert_file} / key {key_file}: {exc}",
                           hint="give a PEM certificate and its unencrypted PEM key, or leave cert_file out "
                                "to have one made") from None
    return ctx
