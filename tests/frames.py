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


def relabel_point_set(data, old, new):
    """A stream (bytes) with every LANDMARKS frame of point set OLD relabelled NEW and its CRC
    redone (schemas/landmarks.frame: the payload starts with the u32 point set); other frames
    unchanged. Tests feed the same points to a program as another point set with it."""
    out = bytearray()
    i = 0
    while i < len(data):
        n = struct.unpack_from('<I', data, i + 8)[0]
        hdr, pl = bytearray(data[i:i + 32]), bytearray(data[i + 32:i + 32 + n])
        if struct.unpack_from('<H', hdr, 6)[0] == TYPES['LANDMARKS'] and \
                struct.unpack_from('<I', pl, 0)[0] == old:
            struct.pack_into('<I', pl, 0, new)
            struct.pack_into('<I', hdr, 12, zlib.crc32(bytes(pl)) & 0xffffffff)
        out += hdr + pl
        i += 32 + n
    return bytes(out)


if __name__ == '__main__':
    # python3 tests/frames.py relabel OLD NEW < IN > OUT  (relabel_point_set on a file)
    import sys
    if len(sys.argv) != 4 or sys.argv[1] != 'relabel':
        sys.exit('usage: python3 tests/frames.py relabel OLD NEW <IN >OUT')
    sys.stdout.buffer.write(relabel_point_set(sys.stdin.buffer.read(), int(sys.argv[2]), int(sys.argv[3])))
