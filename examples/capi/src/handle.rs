//! Handles: how an object lives in caller storage, and how a call knows that a pointer it is
//! given is one.
//!
//! Every object starts with a [`Tag`] written when `hq_*_init` has built it and cleared by
//! `hq_*_deinit`: a magic number, the object's kind, its scalar type, the layout version
//! and the address the object was built at. A call checks the pointer before it forms any
//! reference through it: not NULL, aligned for the object, and a tag equal to the one the
//! object would carry at that very address. So never-initialised or overwritten storage
//! (no magic), another kind of object (kind), an `f32` object taken for an `f64` one
//! (scalar), a deinitialised object (tag cleared) and a copy of an object (address) are all
//! refused with `HQ_STATUS_BAD_HANDLE`. Only the tag's 16 bytes at the pointer are read
//! before the tag has matched.
//!
//! The address binds an object to its storage: a flight refers to itself and must not
//! move, and no object needs to (build a new one from the same parameters instead).
//!
//! Every object also keeps the last error of the calls made on it ([`LastError`]), which
//! `hq_*_last_error` reads.

use core::ffi::{c_char, CStr};
use core::mem::{align_of, size_of};
use core::ptr;
use core::sync::atomic::{AtomicI32, AtomicPtr, AtomicU32, Ordering::Relaxed};

use crate::{HqError, HqStatus};

/// `"HQTG"`: the first word of every live object.
const MAGIC: u32 = 0x4851_5447;

/// The layout version: changes whenever the layout of an object (or of its tag) changes.
pub(crate) const LAYOUT_VERSION: u16 = 1;

/// The kinds of objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum Kind {
    /// A vehicle model.
    Model = 1,
    /// An allocator.
    Allocator = 2,
    /// A flight (context and configuration state).
    Flight = 3,
}

/// The first bytes of every object, at offset 0 whatever the object (so that one kind of
/// object read as another is told apart by its tag alone).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Tag {
    magic: u32,
    kind: u8,
    /// Bytes of the scalar type: 4 (`f32`) or 8 (`f64`).
    scalar: u8,
    version: u16,
    /// The address the object was built at.
    address: usize,
}

/// The tag of a deinitialised object (and of storage whose init has begun).
const CLEARED: Tag = Tag {
    magic: 0,
    kind: 0,
    scalar: 0,
    version: 0,
    address: 0,
};

/// An opaque C type and the object behind it.
pub(crate) trait Object {
    /// What the storage holds after the tag and the last error.
    type Value;
    /// The kind written into the tag.
    const KIND: Kind;
    /// Bytes of the scalar type.
    const SCALAR: u8;
    /// The argument name an error about such a handle gives (`"model"`, …).
    const NAME: &'static CStr;
}

/// Implements [`Object`] for an opaque C type: `object!(HqModel, VehicleModel<f32>, Model,
/// 4, c"model")` (the type itself is declared where cbindgen can read it).
macro_rules! object {
    ($name:ty, $value:ty, $kind:ident, $scalar:literal, $field:literal) => {
        impl $crate::handle::Object for $name {
            type Value = $value;
            const KIND: $crate::handle::Kind = $crate::handle::Kind::$kind;
            const SCALAR: u8 = $scalar;
            const NAME: &'static core::ffi::CStr = $field;
        }
    };
}

/// An object in caller storage.
#[repr(C)]
pub(crate) struct Handle<V> {
    tag: Tag,
    last: LastError,
    /// The object.
    pub(crate) value: V,
}

fn tag_of<O: Object>(address: usize) -> Tag {
    Tag {
        magic: MAGIC,
        kind: O::KIND as u8,
        scalar: O::SCALAR,
        version: LAYOUT_VERSION,
        address,
    }
}

/// Bytes of storage an `O` needs.
pub(crate) const fn size<O: Object>() -> usize {
    size_of::<Handle<O::Value>>()
}

/// Alignment an `O`'s storage needs.
pub(crate) const fn align<O: Object>() -> usize {
    align_of::<Handle<O::Value>>()
}

/// `p` as the object it claims to be, if it passes every check (see the module's doc);
/// else `None`, having read nothing but (if `p` is non-null and aligned) the tag.
///
/// # Safety
/// `p` is NULL or points to at least 16 readable bytes (the tag); if the tag matches, to a
/// live object of its kind (what `hq_*_init` put there and no `hq_*_deinit` has ended).
pub(crate) unsafe fn checked<O: Object>(p: *const O) -> Option<*mut Handle<O::Value>> {
    let h = p.cast::<Handle<O::Value>>().cast_mut();
    if h.is_null() || !(h as usize).is_multiple_of(align::<O>()) {
        return None;
    }
    // Read as foreign memory: the bytes may be anything the caller left there.
    let tag = ptr::read_volatile(h.cast::<Tag>());
    (tag == tag_of::<O>(h as usize)).then_some(h)
}

/// Whether `[a, a + a_len)` and `[b, b + b_len)` share a byte.
pub(crate) fn overlap(a: *const u8, a_len: usize, b: *const u8, b_len: usize) -> bool {
    let (a, b) = (a as usize, b as usize);
    a < b.saturating_add(b_len) && b < a.saturating_add(a_len)
}

/// `storage` as the slot of an `O`, or the error naming the argument that is wrong.
pub(crate) fn slot<O: Object>(
    storage: *mut u8,
    size: usize,
) -> Result<*mut Handle<O::Value>, HqError> {
    if storage.is_null() {
        return Err(HqError::bad_argument(c"storage"));
    }
    if !(storage as usize).is_multiple_of(align::<O>()) {
        return Err(HqError::bad_argument(c"storage").with_value(storage as usize as f64));
    }
    if size < self::size::<O>() {
        return Err(HqError::bad_argument(c"size").with_value(size as f64));
    }
    Ok(storage.cast())
}

/// Ends whatever object `slot` held: its tag is cleared, so every pointer to it is refused
/// from now on (called when an init's arguments have passed, before it builds anything).
///
/// # Safety
/// `slot` comes from [`slot`].
pub(crate) unsafe fn invalidate<V>(slot: *mut Handle<V>) {
    ptr::write_volatile(ptr::addr_of_mut!((*slot).tag), CLEARED);
}

/// Starts an object's last error at "no error" (before its value is built in place).
///
/// # Safety
/// `slot` comes from [`slot`].
pub(crate) unsafe fn clear_last_error<V>(slot: *mut Handle<V>) {
    ptr::addr_of_mut!((*slot).last).write(LastError::NONE);
}

/// Writes the tag of a fully built object: from now on `slot` is a handle.
///
/// # Safety
/// `slot` comes from [`slot`], its last error and value are written.
pub(crate) unsafe fn seal<O: Object>(slot: *mut Handle<O::Value>) -> *mut O {
    ptr::write_volatile(ptr::addr_of_mut!((*slot).tag), tag_of::<O>(slot as usize));
    slot.cast()
}

/// Moves `value` into `slot` and seals it.
///
/// # Safety
/// `slot` comes from [`slot`].
pub(crate) unsafe fn emplace<O: Object>(slot: *mut Handle<O::Value>, value: O::Value) -> *mut O {
    clear_last_error(slot);
    ptr::addr_of_mut!((*slot).value).write(value);
    seal::<O>(slot)
}

/// Ends the object at `p` (drops it and clears its tag), or refuses a bad handle.
///
/// # Safety
/// As [`checked`].
pub(crate) unsafe fn deinit<O: Object>(p: *mut O) -> HqStatus {
    let Some(h) = checked(p) else {
        return HqStatus::BadHandle;
    };
    invalidate(h);
    ptr::drop_in_place(ptr::addr_of_mut!((*h).value));
    HqStatus::Ok
}

/// Records `e` as the object's last error and returns its status.
///
/// # Safety
/// `h` comes from [`checked`].
pub(crate) unsafe fn record<V>(h: *mut Handle<V>, e: HqError) -> HqStatus {
    (*ptr::addr_of!((*h).last)).record(&e);
    e.status
}

/// Runs `body` on the object behind a handle and records its outcome as the last error;
/// a pointer that fails the check gets `HQ_STATUS_BAD_HANDLE` (and nothing runs).
///
/// # Safety
/// As [`checked`].
pub(crate) unsafe fn call<O: Object>(
    p: *const O,
    body: impl FnOnce(*mut Handle<O::Value>) -> Result<(), HqError>,
) -> HqStatus {
    let Some(h) = checked(p) else {
        return HqStatus::BadHandle;
    };
    let e = body(h).err().unwrap_or(HqError::NONE);
    record(h, e)
}

/// Writes the last error of the object at `p` into `out`: `HQ_STATUS_BAD_HANDLE` naming
/// the handle if `p` fails the check.
///
/// # Safety
/// As [`checked`]; `out` is NULL or points to writable memory for an `HqError`.
pub(crate) unsafe fn last_error<O: Object>(p: *const O, out: *mut HqError) -> HqStatus {
    let e = match checked(p) {
        Some(h) => (*ptr::addr_of!((*h).last)).read(),
        None => HqError::bad_handle(O::NAME),
    };
    match crate::aligned_mut(out) {
        Some(o) => {
            *o = e;
            if e.status == HqStatus::BadHandle {
                HqStatus::BadHandle
            } else {
                HqStatus::Ok
            }
        }
        None => HqStatus::BadArgument,
    }
}

/// The last error of the calls on one object: its status, field, value and configuration.
///
/// Written with relaxed atomic stores, so that calls on a model that several threads share
/// (they only read it otherwise) stay free of data races; if two such calls fail at the same
/// time, the last error may mix their fields.
#[repr(C)]
pub(crate) struct LastError {
    status: AtomicU32,
    configuration: AtomicI32,
    field: AtomicPtr<c_char>,
    /// The value's bits, low word first (no 64-bit atomics on every target).
    value: [AtomicU32; 2],
}

impl LastError {
    /// "No error".
    #[allow(clippy::declare_interior_mutable_const)]
    const NONE: LastError = LastError {
        status: AtomicU32::new(HqStatus::Ok as u32),
        configuration: AtomicI32::new(-1),
        field: AtomicPtr::new(ptr::null_mut()),
        value: [
            AtomicU32::new(f64::NAN.to_bits() as u32),
            AtomicU32::new((f64::NAN.to_bits() >> 32) as u32),
        ],
    };

    fn record(&self, e: &HqError) {
        let bits = e.value.to_bits();
        self.status.store(e.status as u32, Relaxed);
        self.configuration.store(e.configuration, Relaxed);
        self.field.store(e.field.cast_mut(), Relaxed);
        self.value[0].store(bits as u32, Relaxed);
        self.value[1].store((bits >> 32) as u32, Relaxed);
    }

    fn read(&self) -> HqError {
        let bits =
            u64::from(self.value[0].load(Relaxed)) | (u64::from(self.value[1].load(Relaxed)) << 32);
        HqError {
            status: HqStatus::from_code(self.status.load(Relaxed)),
            field: self.field.load(Relaxed).cast_const(),
            value: f64::from_bits(bits),
            configuration: self.configuration.load(Relaxed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Probe;
    object!(Probe, [u64; 4], Allocator, 8, c"probe");
    struct OtherKind;
    object!(OtherKind, [u64; 4], Model, 8, c"other");
    struct OtherScalar;
    object!(OtherScalar, [u64; 4], Allocator, 4, c"other");

    #[repr(C, align(16))]
    struct Storage([u8; 256]);

    fn built(storage: &mut Storage) -> *mut Probe {
        let slot = slot::<Probe>(storage.0.as_mut_ptr(), 256).unwrap();
        unsafe { emplace::<Probe>(slot, [1, 2, 3, 4]) }
    }

    #[test]
    fn a_built_object_passes_and_everything_else_is_refused() {
        let mut s = Storage([0; 256]);
        assert!(
            unsafe { checked::<Probe>(s.0.as_ptr().cast()) }.is_none(),
            "zeroed"
        );
        s.0.fill(0xA5);
        assert!(
            unsafe { checked::<Probe>(s.0.as_ptr().cast()) }.is_none(),
            "0xA5"
        );
        let p = built(&mut s);
        let h = unsafe { checked(p) }.expect("the object as built");
        assert_eq!(unsafe { (*h).value }, [1, 2, 3, 4]);
        assert!(unsafe { checked::<OtherKind>(p.cast()) }.is_none(), "kind");
        assert!(
            unsafe { checked::<OtherScalar>(p.cast()) }.is_none(),
            "scalar"
        );
        assert!(
            unsafe { checked::<Probe>(core::ptr::null()) }.is_none(),
            "null"
        );
        let misaligned = unsafe { s.0.as_ptr().add(8) }.cast::<Probe>();
        assert!(
            unsafe { checked::<Probe>(misaligned) }.is_none(),
            "misaligned"
        );
        // A copy (at another address) is refused; the original still passes.
        let mut copy = Storage([0; 256]);
        copy.0.copy_from_slice(&s.0);
        assert!(
            unsafe { checked::<Probe>(copy.0.as_ptr().cast()) }.is_none(),
            "copy"
        );
        assert!(unsafe { checked(p) }.is_some());
        // Each part of the tag counts: a flipped bit anywhere in it is refused.
        for byte in 0..size_of::<Tag>() {
            let mut t = Storage([0; 256]);
            let q = built(&mut t);
            unsafe { *q.cast::<u8>().add(byte) ^= 1 };
            assert!(unsafe { checked(q) }.is_none(), "tag byte {byte} flipped");
        }
        assert_eq!(unsafe { deinit(p) }, HqStatus::Ok);
        assert!(unsafe { checked(p) }.is_none(), "deinitialised");
        assert_eq!(unsafe { deinit(p) }, HqStatus::BadHandle, "twice");
    }

    #[test]
    fn storage_is_refused_naming_the_argument() {
        let mut s = Storage([0; 256]);
        let name = |r: Result<*mut Handle<[u64; 4]>, HqError>| {
            let e = r.err().unwrap();
            unsafe { CStr::from_ptr(e.field) }.to_str().unwrap()
        };
        assert_eq!(name(slot::<Probe>(ptr::null_mut(), 256)), "storage");
        assert_eq!(
            name(slot::<Probe>(unsafe { s.0.as_mut_ptr().add(1) }, 255)),
            "storage"
        );
        assert_eq!(
            name(slot::<Probe>(s.0.as_mut_ptr(), size::<Probe>() - 1)),
            "size"
        );
        assert!(slot::<Probe>(s.0.as_mut_ptr(), size::<Probe>()).is_ok());
    }

    #[test]
    fn the_last_error_round_trips_and_a_bad_handle_names_itself() {
        let mut s = Storage([0; 256]);
        let p = built(&mut s);
        let e = HqError::bad_argument(c"request").with_value(-2.5e300);
        assert_eq!(unsafe { call(p, |_| Err(e)) }, HqStatus::BadArgument);
        let mut got = HqError::NONE;
        assert_eq!(unsafe { last_error(p, &mut got) }, HqStatus::Ok);
        assert_eq!(
            (got.status, got.field, got.value),
            (e.status, e.field, e.value)
        );
        assert_eq!(unsafe { call(p, |_| Ok(())) }, HqStatus::Ok);
        assert_eq!(unsafe { last_error(p, &mut got) }, HqStatus::Ok);
        assert_eq!((got.status, got.field), (HqStatus::Ok, ptr::null()));
        let stranger = s.0.as_ptr().wrapping_add(16).cast::<Probe>();
        assert_eq!(
            unsafe { last_error(stranger, &mut got) },
            HqStatus::BadHandle
        );
        assert_eq!(unsafe { CStr::from_ptr(got.field) }, c"probe");
        assert!(overlap(s.0.as_ptr(), 16, s.0.as_ptr().wrapping_add(15), 1));
        assert!(!overlap(s.0.as_ptr(), 16, s.0.as_ptr().wrapping_add(16), 1));
    }
}
