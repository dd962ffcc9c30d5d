"""An independent (Python, stdlib-only) writer of avface frames, for building canned and
deliberately broken streams in tests. It follows schemas/README.md, not the C code, so tests
that read its output also check the C reader against the written spec."""
import struct
import zlib

TYPES = {'AUDIO': 1, 'PLP': 2, 'PSPP': 3, 'COLOR': 4, 'DEPTH': 5, 'LANDMARKS': 6, 'FIT': 7,
         'MOUTH': 8, 'FACE': 9, 'MARKERS': 10, 'LABEL': 11, 'END': 12}


def frame(ftype, seq, t_us, payload, crc=None, version=1, magic=b'AVFR'):
    t = TYPES.get(ftype, ftype)
    c = zlib.crc32(payload) & 0xffffffff if crc is None else crc
    return magic + struct.pack('<HHIIQq', version, t, len(payload), c, seq, t_us) + payload


def audio(samples, rate=16000):
    return struct.pack('<II', rate, len(samples)) + struct.pack('<%df' % len(samples), *samples)


def end(frames):
    return struct.pack('<Q', frames)


def face_payload(rotation, translation, weights):
    """A FACE payload (schemas/face.frame): rotation quaternion (w, x, y, z), translation in cm,
    the expression weights."""
    return (struct.pack('<4f3fI', *rotation, *translation, len(weights)) +
            struct.pack('<%df' % len(weights), *weights))


def model_expr_names(path, n=53):
    """The first n expression names of a face model file (schemas/facemodel.md: NUL-terminated,
    in the ICT order that starts at browDown_L)."""
    data = open(path, 'rb').read()
    return [s.decode() for s in data[data.index(b'browDown_L\0'):].split(b'\0')[:n]]
